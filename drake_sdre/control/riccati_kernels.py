"""Compiled kernels of one controller evaluation: the SDC Hamiltonian, its
eigendecomposition, the eigenvector-form gain [E4], [E5], the PD-type gains [E15] and the
r law (docs/method.md §3, "The compiled path").

They compute what drake_sdre.control.riccati's eigenvector form,
drake_sdre.model.dynamics' SDC pair, drake_sdre.control.gains and
drake_sdre.control.scaling_law compute with NumPy (the reference they are tested against,
to 1e-12), in scalar loops over the small matrices instead of some seventy NumPy calls.
The eigendecomposition stays LAPACK's real dgeev (numba's binding of the library scipy
calls), inside the kernel.

Written to compile in seconds rather than minutes: scalar loops and fresh arrays only, no
slice assignment, one LU and one product (real). The stable eigenvectors are kept in
LAPACK's real packing Y1 (a complex pair v, conj v as the columns Re v, Im v): Y1 = V1 T
with T block diagonal, so K_ss = Y2 Y1^-1 and V1^-1 = T^-1 Y1^-1 come from a real LU, and
the complex modes enter only W. Where the eigenvector form is not reliable (see
drake_sdre.control.riccati) ``modal_gains`` returns NOT_RELIABLE and the caller takes the NumPy
path (the robust form).

Pure numerics: nothing here builds a Drake system.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import lapack

from drake_sdre.control.riccati import IMAGINARY_AXIS_MARGIN, MODAL_CONDITION_LIMIT
from drake_sdre.core import _numba
from drake_sdre.core._numba import compiled

__all__ = [
    "MODAL_OK",
    "NOT_FINITE",
    "NOT_RELIABLE",
    "compiled_gains",
    "filtered_dynamics",
    "load",
    "modal_gains",
    "scaling_rate_terms",
    "sdc_hamiltonian",
    "warm_gains",
]

MODAL_OK = 0
NOT_RELIABLE = 1  # the eigenvector form does not apply here: take the robust form
NOT_FINITE = 2  # the gain overflowed

_JACOBI_SWEEPS = 60
# The warm start's chord steps end where one changes K_ss by at most WARM_TOLERANCE of
# its largest entry; after WARM_ITERATIONS without, the full solve runs.
WARM_TOLERANCE = 1e-12
WARM_ITERATIONS = 12
_loaded = False


def load() -> None:
    """Makes the kernels numba's (they compile, or load from numba's cache, on their first
    call); until then they are plain Python. Needs numba."""
    global _loaded, _eigendecomposition
    if _loaded:
        return
    from numba import types
    from numba.np import linalg

    linalg.ensure_lapack()
    # numba's binding of LAPACK's dgeev (workspace included): the library scipy.linalg
    # calls, so the eigendecomposition is the same as the NumPy path's.
    globals()["_lapack_dgeev"] = linalg._LAPACK().numba_ez_rgeev(types.float64)
    _numba.compile_marked(globals())
    _eigendecomposition = _numba.compile_function(_compiled_eigendecomposition)
    _loaded = True


def _eigendecomposition(hamiltonian):
    """(wr, wi, right eigenvectors as rows, info) of LAPACK's dgeev (replaced by
    ``_compiled_eigendecomposition`` in ``load``)."""
    real_parts, imaginary_parts, _, vectors, info = lapack.dgeev(hamiltonian, compute_vl=0)
    return real_parts, imaginary_parts, np.ascontiguousarray(vectors.T), info


def _compiled_eigendecomposition(hamiltonian):
    """``_eigendecomposition`` in nopython mode; ``hamiltonian`` (column-major) is
    overwritten."""
    order = hamiltonian.shape[0]
    real_parts = np.empty(order)
    imaginary_parts = np.empty(order)
    vectors = np.empty((order, order))  # column-major for LAPACK: row j is vector j
    # JOBVL = N: no left vectors (the VL argument is not referenced).
    info = _lapack_dgeev(ord("d"), ord("N"), ord("V"), order, hamiltonian.ctypes,  # noqa: F821
                         order, real_parts.ctypes, imaginary_parts.ctypes, vectors.ctypes, 1,
                         vectors.ctypes, order)
    return real_parts, imaginary_parts, vectors, info


@compiled
def _swap_rows(matrix, first, second):
    """Swaps two rows in place (nothing for one row)."""
    if first != second:
        for k in range(matrix.shape[1]):
            swap = matrix[first, k]
            matrix[first, k] = matrix[second, k]
            matrix[second, k] = swap


@compiled
def _lu_factor(matrix, pivots):
    """LU with partial pivoting in place; False if the matrix is singular."""
    size = matrix.shape[0]
    for column in range(size):
        pivot = column
        largest = abs(matrix[column, column])
        for row in range(column + 1, size):
            if abs(matrix[row, column]) > largest:
                largest = abs(matrix[row, column])
                pivot = row
        if largest == 0.0:
            return False
        pivots[column] = pivot
        _swap_rows(matrix, column, pivot)
        for row in range(column + 1, size):
            factor = matrix[row, column] / matrix[column, column]
            matrix[row, column] = factor
            for k in range(column + 1, size):
                matrix[row, k] -= factor * matrix[column, k]
    return True


@compiled
def _lu_solve(factors, pivots, solution):
    """Overwrites ``solution`` (the right-hand sides, columns) with factors^-1 solution."""
    size = factors.shape[0]
    columns = solution.shape[1]
    for row in range(size):
        _swap_rows(solution, row, pivots[row])
    for row in range(size):
        for j in range(row):
            factor = factors[row, j]
            for k in range(columns):
                solution[row, k] -= factor * solution[j, k]
    for row in range(size - 1, -1, -1):
        for j in range(row + 1, size):
            factor = factors[row, j]
            for k in range(columns):
                solution[row, k] -= factor * solution[j, k]
        scale = 1.0 / factors[row, row]
        for k in range(columns):
            solution[row, k] *= scale


@compiled
def _solve(matrix, right_hand_side):
    """(matrix^-1 right_hand_side, whether matrix is invertible); the inputs are kept."""
    size = matrix.shape[0]
    factors = np.empty((size, size))
    solution = np.empty((size, right_hand_side.shape[1]))
    for i in range(size):
        for j in range(size):
            factors[i, j] = matrix[i, j]
        for j in range(right_hand_side.shape[1]):
            solution[i, j] = right_hand_side[i, j]
    pivots = np.empty(size, np.int64)
    if not _lu_factor(factors, pivots):
        return solution, False
    _lu_solve(factors, pivots, solution)
    return solution, True


@compiled
def _identity(size):
    identity = np.zeros((size, size))
    for i in range(size):
        identity[i, i] = 1.0
    return identity


@compiled
def _product(left, right):
    """left @ right of real matrices."""
    rows, inner = left.shape
    columns = right.shape[1]
    result = np.zeros((rows, columns))
    for i in range(rows):
        for k in range(inner):
            factor = left[i, k]
            for j in range(columns):
                result[i, j] += factor * right[k, j]
    return result


@compiled
def _transposed(matrix):
    rows, columns = matrix.shape
    result = np.empty((columns, rows))
    for i in range(rows):
        for j in range(columns):
            result[j, i] = matrix[i, j]
    return result


@compiled
def _product_transposed(left, right):
    """left @ right^T of real matrices (the same sums, in the same order, as _product)."""
    return _product(left, _transposed(right))


@compiled
def _symmetrized_block(matrix, row, column, size, scale):
    """(B + B^T) / (2 scale) of the size x size block B of ``matrix`` at (row, column)."""
    result = np.empty((size, size))
    for i in range(size):
        for j in range(size):
            result[i, j] = 0.5 * (matrix[row + i, column + j] + matrix[row + j, column + i]) / scale
    return result


@compiled
def _top_singular_triple(matrix):
    """(sigma_1, u_1, v_1) of a square real matrix (one-sided Jacobi SVD on its rows:
    rotations from the right orthogonalize the columns of matrix, here the rows of its
    transpose, so every loop runs along contiguous memory)."""
    size = matrix.shape[0]
    columns = _transposed(matrix)  # row p holds column p of matrix
    right = _identity(size)  # row p holds column p of V
    for _ in range(_JACOBI_SWEEPS):
        rotated = False
        for p in range(size - 1):
            for q in range(p + 1, size):
                alpha = beta = gamma = 0.0
                for i in range(size):
                    alpha += columns[p, i] * columns[p, i]
                    beta += columns[q, i] * columns[q, i]
                    gamma += columns[p, i] * columns[q, i]
                if abs(gamma) <= 1e-16 * math.sqrt(alpha * beta):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                tangent = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                cosine = 1.0 / math.sqrt(1.0 + tangent * tangent)
                sine = cosine * tangent
                for i in range(size):
                    first, second = columns[p, i], columns[q, i]
                    columns[p, i] = cosine * first - sine * second
                    columns[q, i] = sine * first + cosine * second
                    first, second = right[p, i], right[q, i]
                    right[p, i] = cosine * first - sine * second
                    right[q, i] = sine * first + cosine * second
        if not rotated:
            break
    best, largest = 0, -1.0
    for j in range(size):
        norm = 0.0
        for i in range(size):
            norm += columns[j, i] * columns[j, i]
        if norm > largest:
            best, largest = j, norm
    sigma = math.sqrt(largest)
    left = np.zeros(size)
    right_vector = np.empty(size)
    for i in range(size):
        if sigma > 0.0:
            left[i] = columns[best, i] / sigma
        right_vector[i] = right[best, i]
    if sigma == 0.0:
        left[best] = 1.0  # any unit vector: G = 0
    return sigma, left, right_vector


@compiled
def _symmetric_gain(factor, weight_inverse, norm):
    """factor R^-1 factor^T / norm [E15], 0 for norm 0."""
    size = factor.shape[0]
    if norm == 0.0:
        return np.zeros((size, size))
    gain = _product_transposed(_product(factor, weight_inverse), factor)
    return _symmetrized_block(gain, 0, 0, size, norm)


@compiled
def sdc_hamiltonian(mass, coriolis, damping, riccati_weight_inverse, Q):
    """M^-1, the SDC pair (A, B) of [E7], S = B R^-1 B^T and the Hamiltonian of [E4].

    Args:
        mass: M (N x N, positive definite).
        coriolis: C (N x N).
        damping: D_f (N x N).
        riccati_weight_inverse: the R^-1 of the Riccati solve (N x N).
        Q: the state weight (2N x 2N).

    Returns:
        (M^-1 symmetrized, A, B, S, the Hamiltonian [[A, -S], [-Q, -A^T]] in column-major
        order (LAPACK's), max |H_ij|, whether M is invertible).
    """
    mass_inverse, A, B, S, largest, invertible = _sdc_pair(
        mass, coriolis, damping, riccati_weight_inverse, Q)
    states = A.shape[0]
    hamiltonian = np.empty((2 * states, 2 * states)).T  # column-major
    for i in range(states):
        for j in range(states):
            hamiltonian[i, j] = A[i, j]
            hamiltonian[i, states + j] = -S[i, j]
            hamiltonian[states + i, j] = -Q[i, j]
            hamiltonian[states + i, states + j] = -A[j, i]
    return mass_inverse, A, B, S, hamiltonian, largest, invertible


@compiled
def _sdc_pair(mass, coriolis, damping, riccati_weight_inverse, Q):
    """``sdc_hamiltonian`` without the Hamiltonian: (M^-1, A, B, S, max |H_ij|, whether M
    is invertible)."""
    size = mass.shape[0]
    states = 2 * size
    inverse, invertible = _solve(mass, _identity(size))
    mass_inverse = _symmetrized_block(inverse, 0, 0, size, 1.0)
    friction = np.empty((size, size))
    for i in range(size):
        for j in range(size):
            friction[i, j] = coriolis[i, j] + damping[i, j]
    velocity_block = _product(mass_inverse, friction)
    coupling = _product_transposed(_product(mass_inverse, riccati_weight_inverse), mass_inverse)
    A = np.zeros((states, states))
    B = np.zeros((states, size))
    S = np.zeros((states, states))
    for i in range(size):
        A[i, size + i] = 1.0
        for j in range(size):
            A[size + i, size + j] = -velocity_block[i, j]
            B[size + i, j] = mass_inverse[i, j]
            S[size + i, size + j] = 0.5 * (coupling[i, j] + coupling[j, i])
    largest = 0.0
    for i in range(states):
        for j in range(states):
            largest = max(largest, abs(A[i, j]), abs(S[i, j]), abs(Q[i, j]))
    return mass_inverse, A, B, S, largest, invertible


@compiled
def _complex_expm1(z):
    """exp(z) - 1, accurate for small |z| (NumPy's formula)."""
    half_sine = math.sin(0.5 * z.imag)
    return complex(math.expm1(z.real) * math.cos(z.imag) - 2.0 * half_sine * half_sine,
                   math.exp(z.real) * math.sin(z.imag))


@compiled
def _pair_transform(matrix, pair, inverse):
    """T X T^H (or T^-1 X T^-H with ``inverse``) for the block-diagonal T of the pairs.

    T maps the packed basis to the complex modes (V1 = Y1 T): a pair's block is
    [[1, 1], [i, -i]], its inverse [[1, -i], [1, i]] / 2; a real mode's is 1.
    """
    size = matrix.shape[0]
    rows = np.empty((size, size), np.complex128)
    for i in range(size):
        for j in range(size):
            if pair[i] == 0:
                rows[i, j] = matrix[i, j]
            elif pair[i] == 1:
                if inverse:
                    rows[i, j] = 0.5 * (matrix[i, j] - 1j * matrix[i + 1, j])
                else:
                    rows[i, j] = matrix[i, j] + matrix[i + 1, j]
            elif inverse:
                rows[i, j] = 0.5 * (matrix[i - 1, j] + 1j * matrix[i, j])
            else:
                rows[i, j] = 1j * (matrix[i - 1, j] - matrix[i, j])
    result = np.empty((size, size), np.complex128)
    for i in range(size):
        for j in range(size):
            if pair[j] == 0:
                result[i, j] = rows[i, j]
            elif pair[j] == 1:
                if inverse:
                    result[i, j] = 0.5 * (rows[i, j] + 1j * rows[i, j + 1])
                else:
                    result[i, j] = rows[i, j] + rows[i, j + 1]
            elif inverse:
                result[i, j] = 0.5 * (rows[i, j - 1] - 1j * rows[i, j])
            else:
                result[i, j] = -1j * (rows[i, j - 1] - rows[i, j])
    return result


@compiled
def _gain_at(tau, steady_state, final_weight, packed, packed_inverse, eigenvalues, pair,
             modal_coupling):
    """K(tau) of [E5] by the closed form of drake_sdre.control.riccati; F at tau = 0, K_ss at inf.

    Phi = Y1 E Y1^-1 with E = T e^(Lambda tau) T^-1 real block diagonal (a pair's block
    e^(a tau) [[cos b tau, sin b tau], [-sin b tau, cos b tau]]), and
    W = Y1 Re(T W~ T^H) Y1^T with W~_ij = S~_ij (e^(z_ij tau) - 1) / z_ij.
    """
    size = steady_state.shape[0]
    gain = np.empty((size, size))
    if tau == 0.0 or math.isinf(tau):
        for i in range(size):
            for j in range(size):
                gain[i, j] = final_weight[i, j] if tau == 0.0 else steady_state[i, j]
        return gain
    growths = np.empty(size, np.complex128)
    for i in range(size):
        angle = eigenvalues[i].imag * tau
        growths[i] = math.exp(eigenvalues[i].real * tau) * complex(math.cos(angle),
                                                                   math.sin(angle))
    modal_gramian = np.empty((size, size), np.complex128)
    for i in range(size):
        for j in range(size):
            pair_sum = eigenvalues[i] + eigenvalues[j].conjugate()
            exponent = pair_sum * tau
            # e^(z tau) - 1 from the modes' exponentials where it cannot cancel, else expm1
            if abs(exponent.real) + abs(exponent.imag) > 0.5:
                growth = growths[i] * growths[j].conjugate() - 1.0
            else:
                growth = _complex_expm1(exponent)
            modal_gramian[i, j] = modal_coupling[i, j] * (growth / pair_sum)
    packed_gramian = _pair_transform(modal_gramian, pair, False)
    middle_gramian = np.empty((size, size))
    exponential = np.zeros((size, size))
    for i in range(size):
        for j in range(size):
            middle_gramian[i, j] = packed_gramian[i, j].real
        if pair[i] == 0:
            exponential[i, i] = growths[i].real
        elif pair[i] == 1:
            exponential[i, i] = exponential[i + 1, i + 1] = growths[i].real
            exponential[i, i + 1] = growths[i].imag
            exponential[i + 1, i] = -growths[i].imag
    transition = _product(_product(packed, exponential), packed_inverse)
    gramian = _product_transposed(_product(packed, middle_gramian), packed)
    offset = np.empty((size, size))
    for i in range(size):
        for j in range(size):
            offset[i, j] = final_weight[i, j] - steady_state[i, j]
    system = _product(gramian, offset)
    for i in range(size):
        system[i, i] += 1.0
    middle, invertible = _solve(system, transition)
    if not invertible:
        return np.full((size, size), np.nan)
    correction = _product(_product(_transposed(transition), offset), middle)
    for i in range(size):
        for j in range(size):
            gain[i, j] = steady_state[i, j] + correction[i, j]
    return _symmetrized_block(gain, 0, 0, size, 1.0)


@compiled
def _all_finite(matrix):
    for i in range(matrix.shape[0]):
        for j in range(matrix.shape[1]):
            if not math.isfinite(matrix[i, j]):
                return False
    return True


@compiled
def _failed(status):
    """``modal_gains``' result for a failure: the status and empty outputs."""
    empty = np.zeros((0, 0))
    return status, empty, empty, 0.0, np.zeros(0), np.zeros(0), empty, empty, empty, empty


@compiled
def _record_mode(real_part, imaginary_part, width, column, eigenvalues, pair):
    """A mode's eigenvalue(s) at ``column`` of the packing, and its ``pair`` marks (1 and
    -1 for a pair's Re and Im columns, 0 for a real mode)."""
    eigenvalues[column] = complex(real_part, imaginary_part)
    if width == 2:
        eigenvalues[column + 1] = complex(real_part, -imaginary_part)
        pair[column] = 1
        pair[column + 1] = -1


@compiled
def modal_gains(real_parts, imaginary_parts, vectors, S, final_weight, mass_inverse,
                weight_inverse, time_to_go, law_time_to_go, stable_threshold,
                condition_limit):
    """The eigenvector-form SDDRE gain [E4], [E5] and the PD-type gains [E15] from dgeev's
    eigendecomposition of the Hamiltonian.

    Args:
        real_parts, imaginary_parts: dgeev's wr, wi.
        vectors: dgeev's right eigenvectors, transposed (row j is vector j; LAPACK's
            packing: a complex pair j, j+1 holds Re v and Im v in rows j, j+1).
        S: B R^-1 B^T (2N x 2N).
        final_weight: F (2N x 2N).
        mass_inverse: M^-1 (N x N).
        weight_inverse: R^-1 = R0 / r of [E15] (N x N).
        time_to_go: tau (>= 0, inf for the SDRE gain).
        law_time_to_go: the r law's time-to-go (equal to ``time_to_go`` unless floored).
        stable_threshold: eigenvalues with Re < -stable_threshold are the stable ones.
        condition_limit: the largest cond_F(V1) accepted.

    Returns:
        (status, K(tau), G = K12 M^-1 at the law's time-to-go, its (sigma_1, u_1, v_1),
        K_SP, K_SD, -[K_SP, K_SD], K_ss): status MODAL_OK, NOT_RELIABLE or NOT_FINITE
        (then the rest is empty).
    """
    states = S.shape[0]
    order = real_parts.shape[0]
    count = 0
    for j in range(order):
        if real_parts[j] < -stable_threshold:
            count += 1
    if count != states:
        return _failed(NOT_RELIABLE)
    # The stable vectors in LAPACK's packing [Y1; Y2], their eigenvalues, and pair[k]:
    # 1 for the Re column of a pair, -1 for its Im column, 0 for a real eigenvector.
    packed = np.empty((states, states))
    packed_bottom = np.empty((states, states))
    eigenvalues = np.empty(states, np.complex128)
    pair = np.zeros(states, np.int64)
    column = 0
    j = 0
    while j < order:
        width = 2 if imaginary_parts[j] != 0.0 and j + 1 < order else 1
        if real_parts[j] < -stable_threshold:
            for offset in range(width):
                for i in range(states):
                    packed[i, column + offset] = vectors[j + offset, i]
                    packed_bottom[i, column + offset] = vectors[j + offset, states + i]
            _record_mode(real_parts[j], imaginary_parts[j], width, column, eigenvalues, pair)
            column += width
        j += width
    return _gains_from_modes(packed, packed_bottom, eigenvalues, pair, S, final_weight,
                             mass_inverse, weight_inverse, time_to_go, law_time_to_go,
                             condition_limit)


@compiled
def _gains_from_modes(packed, packed_bottom, eigenvalues, pair, S, final_weight,
                      mass_inverse, weight_inverse, time_to_go, law_time_to_go,
                      condition_limit):
    """``modal_gains`` from the stable modes: [Y1; Y2] in LAPACK's packing (each mode's
    vector of unit norm), their eigenvalues and ``pair`` (1 and -1 for a pair's Re and Im
    columns, 0 for a real mode)."""
    states = S.shape[0]
    size = states // 2
    packed_inverse, invertible = _solve(packed, _identity(states))
    if not invertible:
        return _failed(NOT_RELIABLE)
    # cond_F(V1) with V1's rows scaled to unit norm (riccati.modes_condition), from the
    # packing: a pair's columns hold |v|^2 / 2 each and its rows of V1^-1 = T^-1 Y1^-1
    # twice |row|^2 / 4.
    inverse_norm = 0.0
    for i in range(states):
        row_norm = column_norm = 0.0
        for k in range(states):
            weight = 1.0 if pair[k] == 0 else 2.0
            row_norm += weight * packed[i, k] ** 2
            column_norm += packed_inverse[k, i] ** 2 / weight
        inverse_norm += row_norm * column_norm
    if not math.sqrt(states * inverse_norm) <= condition_limit:
        return _failed(NOT_RELIABLE)
    steady_state = _symmetrized_block(_product(packed_bottom, packed_inverse), 0, 0, states,
                                      1.0)
    packed_coupling = _product_transposed(_product(packed_inverse, S), packed_inverse)
    modal_coupling = _pair_transform(packed_coupling, pair, True)
    gain = _gain_at(time_to_go, steady_state, final_weight, packed, packed_inverse,
                    eigenvalues, pair, modal_coupling)
    floored = law_time_to_go != time_to_go
    law_gain = gain
    if floored:
        law_gain = _gain_at(law_time_to_go, steady_state, final_weight, packed,
                            packed_inverse, eigenvalues, pair, modal_coupling)
    if not (_all_finite(gain) and _all_finite(law_gain)):
        return _failed(NOT_FINITE)
    upper_right = np.empty((size, size))
    law_upper_right = np.empty((size, size))
    lower_right = np.empty((size, size))
    for i in range(size):
        for j in range(size):
            upper_right[i, j] = gain[i, size + j]
            law_upper_right[i, j] = law_gain[i, size + j]
            lower_right[i, j] = gain[size + i, size + j]
    position_factor = _product(upper_right, mass_inverse)
    law_factor = _product(law_upper_right, mass_inverse)
    sigma, left, right = _top_singular_triple(law_factor)
    position_norm = _top_singular_triple(position_factor)[0] if floored else sigma
    velocity_factor = _product(lower_right, mass_inverse)
    velocity_norm = _top_singular_triple(velocity_factor)[0]
    position_gain = _symmetric_gain(position_factor, weight_inverse, position_norm)
    velocity_gain = _symmetric_gain(velocity_factor, weight_inverse, velocity_norm)
    feedback = np.empty((size, states))
    for i in range(size):
        for j in range(size):
            feedback[i, j] = -position_gain[i, j]
            feedback[i, size + j] = -velocity_gain[i, j]
    return (MODAL_OK, gain, law_factor, sigma, left, right, position_gain, velocity_gain,
            feedback, steady_state)


@compiled
def _closed_loop_modes(closed_loop, stable_threshold):
    """(all stable, modes in LAPACK's packing, eigenvalues, pair) of dgeev's
    eigendecomposition of the closed loop A - S K (as ``_gains_from_modes`` takes them);
    not all stable: Re >= -stable_threshold somewhere, a non-finite entry, or dgeev
    failed."""
    states = closed_loop.shape[0]
    packed = np.empty((states, states))
    eigenvalues = np.empty(states, np.complex128)
    pair = np.zeros(states, np.int64)
    if not _all_finite(closed_loop):  # a K that overflowed: LAPACK refuses it
        return False, packed, eigenvalues, pair
    work = np.empty((states, states)).T  # column-major, overwritten by dgeev
    for i in range(states):
        for j in range(states):
            work[i, j] = closed_loop[i, j]
    real_parts, imaginary_parts, vectors, info = _eigendecomposition(work)
    if info != 0:
        return False, packed, eigenvalues, pair
    j = 0
    while j < states:
        if not real_parts[j] < -stable_threshold:
            return False, packed, eigenvalues, pair
        width = 2 if imaginary_parts[j] != 0.0 and j + 1 < states else 1
        for offset in range(width):
            for i in range(states):
                packed[i, j + offset] = vectors[j + offset, i]
        _record_mode(real_parts[j], imaginary_parts[j], width, j, eigenvalues, pair)
        j += width
    return True, packed, eigenvalues, pair


@compiled
def _modal_lyapunov(weight, packed, packed_inverse, eigenvalues, pair):
    """X with A^T X + X A + weight = 0, for A = V Lambda V^-1 (V = Y T: ``packed`` Y in
    LAPACK's packing, ``_pair_transform``'s T) and a symmetric ``weight``.

    In the modes X~ = V^H X V solves conj(Lambda) X~ + X~ Lambda = -V^H weight V, one entry
    at a time; with T^H = D T^-1 (D: 2 on a pair's columns, 1 on a real mode's) the D's
    cancel: X = Y^-T Re(T Z T^H) Y^-1, Z_ij = -(T^-1 Y^T weight Y T^-H)_ij /
    (conj(lambda_i) + lambda_j).
    """
    states = weight.shape[0]
    modal = _pair_transform(_product(_product(_transposed(packed), weight), packed), pair,
                            True)
    for i in range(states):
        for j in range(states):
            modal[i, j] = -modal[i, j] / (eigenvalues[i].conjugate() + eigenvalues[j])
    packed_solution = _pair_transform(modal, pair, False)
    real = np.empty((states, states))
    for i in range(states):
        for j in range(states):
            real[i, j] = packed_solution[i, j].real
    solution = _product(_product(_transposed(packed_inverse), real), packed_inverse)
    return _symmetrized_block(solution, 0, 0, states, 1.0)


@compiled
def _symmetric_eigenvalues(matrix):
    """The eigenvalues of a symmetric matrix (cyclic Jacobi; unordered)."""
    size = matrix.shape[0]
    work = _symmetrized_block(matrix, 0, 0, size, 1.0)
    for _ in range(_JACOBI_SWEEPS):
        off_diagonal = diagonal = 0.0
        for p in range(size):
            diagonal += work[p, p] * work[p, p]
            for q in range(p + 1, size):
                off_diagonal += work[p, q] * work[p, q]
        if off_diagonal <= 1e-32 * diagonal or off_diagonal == 0.0:
            break
        for p in range(size - 1):
            for q in range(p + 1, size):
                if work[p, q] == 0.0:
                    continue
                theta = (work[q, q] - work[p, p]) / (2.0 * work[p, q])
                tangent = (math.copysign(1.0, theta)
                           / (abs(theta) + math.sqrt(1.0 + theta * theta)))
                cosine = 1.0 / math.sqrt(1.0 + tangent * tangent)
                sine = tangent * cosine
                for k in range(size):
                    first, second = work[k, p], work[k, q]
                    work[k, p] = cosine * first - sine * second
                    work[k, q] = sine * first + cosine * second
                for k in range(size):
                    first, second = work[p, k], work[q, k]
                    work[p, k] = cosine * first - sine * second
                    work[q, k] = sine * first + cosine * second
    eigenvalues = np.empty(size)
    for p in range(size):
        eigenvalues[p] = work[p, p]
    return eigenvalues


@compiled
def _scaling_rate_terms(factor, factor_rate, R0, sigma, left, right, e, e_dot, r, r0, rho1,
                       rho2_bar, damping_min, eigenvalue_floor, spectral):
    """``scaling_rate_terms`` in nopython mode (sigma, left, right: ||G||_2, u_1, v_1)."""
    size = factor.shape[0]
    weighted = _product_transposed(R0, factor)  # R0 G^T
    beta = _symmetrized_block(_product(factor, weighted), 0, 0, size, 1.0)
    alpha = _product(factor_rate, weighted)
    if spectral:
        gamma = sigma
        gamma_rate = 0.0
        if gamma > 0.0:
            for i in range(size):
                for j in range(size):
                    gamma_rate += left[i] * factor_rate[i, j] * right[j]
    else:
        gamma = gamma_rate = 0.0
        for i in range(size):
            for j in range(size):
                gamma += factor[i, j] * factor[i, j]
                gamma_rate += factor[i, j] * factor_rate[i, j]
        gamma = math.sqrt(gamma)
        gamma_rate = gamma_rate / gamma if gamma > 0.0 else 0.0
    first = 0.0
    if rho1 != 0.0:
        ratio = gamma_rate / gamma if gamma > 0.0 else 0.0
        difference = np.empty((size, size))
        for i in range(size):
            for j in range(size):
                difference[i, j] = alpha[i, j] + alpha[j, i] - ratio * beta[i, j]
        numerator = 0.0
        for value in _symmetric_eigenvalues(difference):
            numerator = max(numerator, abs(value))
        if numerator != 0.0:
            eigenvalues = _symmetric_eigenvalues(beta)
            smallest, largest = eigenvalues[0], 0.0
            for value in eigenvalues:
                smallest = min(smallest, value)
                largest = max(largest, abs(value))
            smallest = max(smallest, eigenvalue_floor * largest)
            first = math.inf if smallest <= 0.0 else rho1 * r * numerator / smallest
    second = 0.0
    if rho2_bar != 0.0:
        quadratic = speed = 0.0
        for i in range(size):
            speed += e_dot[i] * e_dot[i]
            for j in range(size):
                quadratic += e[i] * beta[i, j] * e[j]
        second = (-rho2_bar * 2.0 * sigma / (1.0 + quadratic) * damping_min * speed
                  * (r - r0) / r)
    return first, second


@compiled
def _evaluation_gains(mass, coriolis, damping, riccati_weight_inverse, Q, F, weight_inverse,
                      time_to_go, law_time_to_go, axis_margin, condition_limit):
    """``sdc_hamiltonian``, dgeev and ``modal_gains`` in one call (see ``compiled_gains``)."""
    mass_inverse, A, B, S, hamiltonian, largest, invertible = sdc_hamiltonian(
        mass, coriolis, damping, riccati_weight_inverse, Q)
    if not invertible:
        return _failed(NOT_RELIABLE), mass_inverse, A, B
    real_parts, imaginary_parts, vectors, info = _eigendecomposition(hamiltonian)
    if info != 0:
        return _failed(NOT_RELIABLE), mass_inverse, A, B
    return (modal_gains(real_parts, imaginary_parts, vectors, S, F, mass_inverse,
                        weight_inverse, time_to_go, law_time_to_go, axis_margin * largest,
                        condition_limit), mass_inverse, A, B)


@compiled
def _closed_loop(A, S, steady_state):
    """A - S K."""
    closed_loop = _product(S, steady_state)
    for i in range(A.shape[0]):
        for j in range(A.shape[0]):
            closed_loop[i, j] = A[i, j] - closed_loop[i, j]
    return closed_loop


@compiled
def _riccati_residual(A, S, Q, steady_state):
    """A^T K + K A - K S K + Q of [E4] for a symmetric K."""
    states = A.shape[0]
    transposed_product = _product(_transposed(A), steady_state)  # A^T K; K A is its transpose
    quadratic = _product(_product(steady_state, S), steady_state)
    residual = np.empty((states, states))
    for i in range(states):
        for j in range(states):
            residual[i, j] = (transposed_product[i, j] + transposed_product[j, i]
                              - quadratic[i, j] + Q[i, j])
    return residual


@compiled
def _failed_warm(mass_inverse, A, B):
    """``_warm_evaluation_gains``' result for a failure."""
    return (_failed(NOT_RELIABLE), mass_inverse, A, B, np.zeros((0, 0)), np.zeros(0),
            np.zeros(0))


@compiled
def _warm_evaluation_gains(mass, coriolis, damping, riccati_weight_inverse, Q, F,
                           weight_inverse, time_to_go, law_time_to_go, axis_margin,
                           condition_limit, previous_steady_state, previous_modes,
                           previous_real_parts, previous_imaginary_parts, tolerance,
                           iterations):
    """``_evaluation_gains`` warm-started (see ``warm_gains``)."""
    mass_inverse, A, B, S, largest, invertible = _sdc_pair(
        mass, coriolis, damping, riccati_weight_inverse, Q)
    if not invertible:
        return _failed_warm(mass_inverse, A, B)
    states = S.shape[0]
    threshold = axis_margin * largest
    steady_state = previous_steady_state
    if previous_modes.shape[0] == 0:  # no modes held: those of A - S K at the start
        stable, modes, eigenvalues, pair = _closed_loop_modes(
            _closed_loop(A, S, steady_state), threshold)
        if not stable:
            return _failed_warm(mass_inverse, A, B)
    else:
        modes = previous_modes
        eigenvalues = np.empty(states, np.complex128)
        pair = np.zeros(states, np.int64)
        for j in range(states):
            eigenvalues[j] = complex(previous_real_parts[j], previous_imaginary_parts[j])
            if previous_imaginary_parts[j] != 0.0:
                pair[j] = 1 if previous_imaginary_parts[j] > 0.0 else -1
    modes_inverse, invertible = _solve(modes, _identity(states))
    if not invertible:
        return _failed_warm(mass_inverse, A, B)
    # Chord steps: Newton's step for K_ss with its Lyapunov operator held at the start's
    # closed loop (whose modes solve it in O(N^3), no eigendecomposition per step).
    converged = False
    for _ in range(iterations):
        update = _modal_lyapunov(_riccati_residual(A, S, Q, steady_state), modes,
                                 modes_inverse, eigenvalues, pair)
        change = largest_entry = 0.0
        for i in range(states):
            for j in range(states):
                steady_state[i, j] = steady_state[i, j] + update[i, j]
                change = max(change, abs(update[i, j]))
                largest_entry = max(largest_entry, abs(steady_state[i, j]))
        if change <= tolerance * largest_entry:
            converged = True
            break
    if not converged:
        return _failed_warm(mass_inverse, A, B)
    stable, packed, eigenvalues, pair = _closed_loop_modes(_closed_loop(A, S, steady_state),
                                                           threshold)
    if not stable:
        return _failed_warm(mass_inverse, A, B)
    # [Y1; K Y1], scaled to unit norm per mode as dgeev scales the Hamiltonian's vectors
    # (the condition check reads the scale).
    packed_bottom = _product(steady_state, packed)
    j = 0
    while j < states:
        width = 1 if pair[j] == 0 else 2
        norm = 0.0
        for offset in range(width):
            for i in range(states):
                norm += packed[i, j + offset] ** 2 + packed_bottom[i, j + offset] ** 2
        scale = 1.0 / math.sqrt(norm)
        for offset in range(width):
            for i in range(states):
                packed[i, j + offset] *= scale
                packed_bottom[i, j + offset] *= scale
        j += width
    real_parts = np.empty(states)
    imaginary_parts = np.empty(states)
    for j in range(states):
        real_parts[j] = eigenvalues[j].real
        imaginary_parts[j] = eigenvalues[j].imag
    return (_gains_from_modes(packed, packed_bottom, eigenvalues, pair, S, F, mass_inverse,
                              weight_inverse, time_to_go, law_time_to_go, condition_limit),
            mass_inverse, A, B, packed, real_parts, imaginary_parts)


def compiled_gains(mass, coriolis, damping, riccati_weight_inverse, Q, F, weight_inverse,
                   time_to_go: float, law_time_to_go: float):
    """One evaluation's gains on the compiled path: ``sdc_hamiltonian``, LAPACK's dgeev and
    ``modal_gains`` (the arguments as theirs). The arrays are passed on C-contiguous, the
    constant ones (D_f, Q, F) read-only as their holders keep them, the others writable,
    so the kernels are compiled for one set of types whatever the caller passes.

    Returns:
        ((status, K(tau), G, sigma_1, u_1, v_1, K_SP, K_SD, -[K_SP, K_SD], K_ss), M^-1, A,
        B): status MODAL_OK,
        NOT_RELIABLE (M singular, dgeev failed or the eigenvector form does not apply:
        take the robust form) or NOT_FINITE.
    """
    return _call("_evaluation_gains",
                 _writable(mass), _writable(coriolis), _read_only(damping),
                 _writable(riccati_weight_inverse), _read_only(Q), _read_only(F),
                 _writable(weight_inverse), float(time_to_go), float(law_time_to_go),
                 IMAGINARY_AXIS_MARGIN, MODAL_CONDITION_LIMIT)


def warm_gains(mass, coriolis, damping, riccati_weight_inverse, Q, F, weight_inverse,
               time_to_go: float, law_time_to_go: float, previous_steady_state,
               previous_modes=None):
    """``compiled_gains`` warm-started from the previous sample (docs/method.md §3, "Warm
    start"): K_ss by chord steps from the previous K_ss (Newton's step with the Lyapunov
    operator of the previous closed loop, solved in its modes), then the modes of the
    closed loop A - S K_ss at the solution (one 2N x 2N dgeev, where the Hamiltonian's is
    4N x 4N) give the finite-horizon gain [E5] as ``compiled_gains``' do.

    Args:
        previous_steady_state: the K_ss to start from (2N x 2N, symmetric).
        previous_modes: (vectors, real parts, imaginary parts) of the previous closed loop,
            as this function returned them; None: those of A - S K at the start (one more
            dgeev).
        the others: as ``compiled_gains``.

    Returns:
        (as ``compiled_gains``' result, then the closed loop's modes for the next sample's
        ``previous_modes``); status NOT_RELIABLE also where the chord steps do not
        converge in WARM_ITERATIONS or a closed loop is not stable beyond the margin of
        the Hamiltonian's: then the caller takes ``compiled_gains``.
    """
    if previous_modes is None:
        previous_modes = (np.zeros((0, 0)), np.zeros(0), np.zeros(0))
    vectors, real_parts, imaginary_parts = previous_modes
    (gains, mass_inverse, A, B, vectors, real_parts, imaginary_parts) = _call(
        "_warm_evaluation_gains",
        _writable(mass), _writable(coriolis), _read_only(damping),
        _writable(riccati_weight_inverse), _read_only(Q), _read_only(F),
        _writable(weight_inverse), float(time_to_go), float(law_time_to_go),
        IMAGINARY_AXIS_MARGIN, MODAL_CONDITION_LIMIT, np.array(previous_steady_state,
                                                               dtype=np.float64),
        _writable(vectors), _writable(real_parts), _writable(imaginary_parts),
        WARM_TOLERANCE, WARM_ITERATIONS)
    return (gains, mass_inverse, A, B), (vectors, real_parts, imaginary_parts)


def scaling_rate_terms(factor, factor_rate, R0, top_singular, e, e_dot, r: float, r0: float,
                       rho1: float, rho2_bar: float, damping_min: float,
                       eigenvalue_floor: float, spectral: bool) -> tuple[float, float]:
    """The two terms of r' [E16], [E34] on the compiled path (drake_sdre.control.scaling_law's
    ``rho1_rate`` and ``rho2_rate``; the arrays coerced as in ``compiled_gains``).

    Args:
        factor: G (N x N).
        factor_rate: the estimate of G'.
        R0: the nominal inverse input weight.
        top_singular: (||G||_2, u_1, v_1).
        e, e_dot: the position and velocity errors.
        r, r0: the scaling factor that acts and its initial value.
        rho1, rho2_bar: the gains.
        damping_min: lambda_min(D_f).
        eigenvalue_floor: eps of the EIGENVALUE_FLOOR law, 0 for the literal lambda_min.
        spectral: gamma = ||G||_2 (else ||G||_F, docs/method.md §11 b).

    Returns:
        (rho1 term, rho2 term); the first is inf where lambda_min(beta) <= 0 and its
        numerator is not 0.
    """
    sigma, left, right = top_singular
    return _call("_scaling_rate_terms",
                 _writable(factor), _writable(factor_rate), _read_only(R0), float(sigma),
                 _writable(left), _writable(right), _writable(e), _writable(e_dot), float(r),
                 float(r0), float(rho1), float(rho2_bar), float(damping_min),
                 float(eigenvalue_floor), bool(spectral))


@compiled
def _filtered_dynamics(law_factor, continuous_state, time_constant, R0, sigma, left, right,
                       error, r, r0, rho1, rho2_bar, damping_min, eigenvalue_floor, spectral,
                       r_max):
    """``filtered_dynamics`` in nopython mode."""
    size = law_factor.shape[0]
    derivative = np.empty(1 + size * size)
    factor_rate = np.empty((size, size))
    for i in range(size):
        for j in range(size):
            factor_rate[i, j] = ((law_factor[i, j] - continuous_state[1 + i * size + j])
                                 / time_constant)
            derivative[1 + i * size + j] = factor_rate[i, j]
    first, second = _scaling_rate_terms(law_factor, factor_rate, R0, sigma, left, right,
                                        error[:size], error[size:], r, r0, rho1, rho2_bar,
                                        damping_min, eigenvalue_floor, spectral)
    rate = first + second
    derivative[0] = 0.0 if (r >= r_max and rate > 0.0) else rate
    return derivative, first, second


def filtered_dynamics(law_factor, continuous_state, time_constant: float, R0, top_singular,
                      error, r: float, r0: float, rho1: float, rho2_bar: float,
                      damping_min: float, eigenvalue_floor: float, spectral: bool,
                      r_max: float) -> tuple[np.ndarray, float, float]:
    """The continuous controller's derivatives [r', vec z'] with the filter's
    z' = (G - z) / tau_d (docs/method.md §11 c) and r' of ``scaling_rate_terms``, held at 0
    once r >= r_max while it would grow (the SATURATION law; inf for the others).

    Args:
        law_factor: G.
        continuous_state: [r, vec z] (the controller's continuous state).
        time_constant: tau_d.
        R0, top_singular: as ``scaling_rate_terms``.
        error: x - x_d = [e; e'].
        r, r0, rho1, rho2_bar, damping_min, eigenvalue_floor, spectral: as
            ``scaling_rate_terms`` (rho1 = rho2_bar = 0 for the CONSTANT law).
        r_max: the SATURATION law's bound.

    Returns:
        ([r', vec z'], rho1 term, rho2 term).
    """
    sigma, left, right = top_singular
    return _call("_filtered_dynamics",
                 _writable(law_factor), _writable(continuous_state), float(time_constant),
                 _read_only(R0), float(sigma), _writable(left), _writable(right),
                 _writable(error), float(r), float(r0), float(rho1), float(rho2_bar),
                 float(damping_min), float(eigenvalue_floor), bool(spectral), float(r_max))


def _call(kernel: str, *arguments):
    """The kernel named ``kernel``, called after ``load`` (looked up then: before, the name
    holds the plain Python function), a signal's exception raised as itself."""
    load()
    return _numba.call(globals()[kernel], *arguments)


def _writable(array: np.ndarray) -> np.ndarray:
    """``array`` as a writable C-contiguous float64 array (itself where it is one)."""
    if array.flags.c_contiguous and array.flags.writeable and array.dtype == np.float64:
        return array
    return np.array(array, dtype=np.float64, order="C")


def _read_only(array: np.ndarray) -> np.ndarray:
    """``array`` C-contiguous and read-only (a read-only view of a writable one)."""
    array = np.ascontiguousarray(array, dtype=np.float64)
    if array.flags.writeable:
        array = array.view()
        array.setflags(write=False)
    return array
