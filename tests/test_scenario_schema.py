"""The scenario schema: nested groups, enums, dotted names and their flat aliases, defaults
read from the library, tunables derived from the schema."""

from __future__ import annotations

import dataclasses
import inspect
import json
import re
from pathlib import Path

import pytest
from pydrake.systems.analysis import SimulatorConfig

from drake_sdre.apps.sweep import parse_param
from drake_sdre.control.riccati import RiccatiForm
from drake_sdre.control.scaling_law import NormOption, RiccatiWeight, RLaw, RLawOptions
from drake_sdre.control.sddre_parameters import FactorRate, GainMode, SDDREParameters
from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments import scenario_loading, series
from drake_sdre.experiments.scenario_loading import load_scenario, parse_override, scenario_names
from drake_sdre.experiments.series import load_series
from drake_sdre.experiments.settings import (
    ControllerKind,
    LearningKind,
    Scenario,
    resolve_setting,
    setting_aliases,
    tunable_settings,
)
from drake_sdre.experiments.trials import DivergenceBounds
from drake_sdre.learning.rules import PDTypeRule
from drake_sdre.model.kinematics import Elbow

# The flat names of the scenario before it was nested (every README command uses them):
# each must keep naming the same setting.
FLAT_NAMES = {
    "name": "name", "description": "description", "trials": "trials", "t_final": "t_final",
    "grid_step": "grid_step", "file": "model.file", "literal_inertias": "model.literal_inertias",
    "pendulum_com_distance": "model.pendulum_com_distance", "start": "motion.start",
    "target": "motion.target", "initial_position": "motion.initial_position",
    "target_position": "motion.target_position", "elbow": "motion.elbow",
    "trajectory_duration": "motion.trajectory_duration", "controller": "controller.kind",
    "gain_mode": "controller.gain_mode", "Q": "controller.Q", "F": "controller.F",
    "F_over_Q": "controller.F_over_Q", "R0": "controller.R0", "r0": "controller.r0",
    "rho1": "controller.rho1", "rho2_bar": "controller.rho2_bar",
    "riccati_weight": "controller.riccati_weight",
    "derivative_time_constant": "controller.derivative_time_constant",
    "Kp": "controller.Kp", "Kd": "controller.Kd", "sample_period": "controller.sample_period",
    "r_law": "r_law.law", "r_max_over_r0": "r_law.r_max_over_r0",
    "eigenvalue_floor": "r_law.eigenvalue_floor", "time_to_go_floor": "r_law.time_to_go_floor",
    "norm": "r_law.norm", "learning": "learning.rule", "beta_R": "learning.beta_R",
    "alpha_L": "learning.alpha_L", "beta_T": "learning.beta_T",
    "position_only_correction": "learning.position_only_correction",
    "ilc_gain_P": "learning.ilc_gain_P", "ilc_gain_D": "learning.ilc_gain_D",
    "lookahead_samples": "learning.lookahead_samples",
    "q_filter_cutoff": "learning.q_filter_cutoff",
    "plant_payload_mass": "mismatch.plant_payload_mass",
    "controller_payload_mass": "mismatch.controller_payload_mass",
    "plant_damping": "mismatch.plant_damping",
    "controller_damping": "mismatch.controller_damping", "accuracy": "simulator.accuracy",
    "max_abs_velocity": "divergence.max_abs_velocity",
    "max_abs_torque": "divergence.max_abs_torque", "max_scaling": "divergence.max_scaling",
}

# The settings a built experiment could switch before the schema was nested.
FORMER_TUNABLES = {
    "trials", "Q", "F", "F_over_Q", "R0", "r0", "rho1", "rho2_bar", "r_law",
    "r_max_over_r0", "eigenvalue_floor", "time_to_go_floor", "norm", "riccati_weight",
    "derivative_time_constant", "gain_mode", "Kp", "Kd", "learning", "beta_R", "alpha_L",
    "beta_T", "position_only_correction", "ilc_gain_P", "ilc_gain_D", "lookahead_samples",
    "q_filter_cutoff", "max_abs_velocity", "max_abs_torque", "max_scaling"}

# A value for each flat name that differs from the regulation scenario's.
CHANGED_VALUES = {"trials": 2, "rho1": 2.5, "Q": [1, 2, 3, 4, 5, 6], "r_law": "literal",
                  "controller": "pd", "learning": "none", "accuracy": 1e-5, "elbow": "elbow_down",
                  "plant_payload_mass": 0.3, "max_scaling": 50.0, "norm": "frobenius",
                  "position_only_correction": True, "lookahead_samples": 3}


@pytest.mark.parametrize(("flat", "path"), FLAT_NAMES.items())
def test_every_former_flat_name_names_its_setting(flat, path):
    assert resolve_setting(flat) == path
    assert resolve_setting(path) == path


@pytest.mark.parametrize(("key", "value"), CHANGED_VALUES.items())
def test_a_flat_alias_a_dotted_name_and_a_group_mapping_load_the_same(key, value):
    path = resolve_setting(key)
    regulation = load_scenario("regulation").settings()
    by_alias = load_scenario("regulation", {key: value}).settings()
    by_path = load_scenario("regulation", {path: value}).settings()
    assert by_alias == by_path
    assert by_alias[path] != regulation[path]
    assert {k for k in regulation if regulation[k] != by_alias[k]} == {path}
    if "." in path:
        group, _, leaf = path.partition(".")
        assert load_scenario("regulation", {group: {leaf: value}}).settings() == by_alias


def test_choices_load_as_the_library_enums():
    scenario = load_scenario("regulation", {"r_law": "literal", "norm": "frobenius",
                                            "riccati_weight": "nominal",
                                            "riccati_form": "robust",
                                            "factor_rate": "directional"})
    assert scenario.controller.kind is ControllerKind.SDDRE
    assert scenario.controller.factor_rate is FactorRate.DIRECTIONAL
    assert scenario.controller.riccati_form is RiccatiForm.ROBUST
    assert scenario.controller.gain_mode is GainMode.SDDRE
    assert scenario.controller.riccati_weight is RiccatiWeight.NOMINAL
    assert scenario.r_law.law is RLaw.LITERAL and scenario.r_law.norm is NormOption.FROBENIUS
    assert scenario.learning.rule is LearningKind.REGULATION
    assert scenario.motion.elbow is Elbow.UP


def test_defaults_are_the_librarys():
    """Settings that are library parameters take their defaults from the library."""
    scenario = Scenario()
    assert scenario.r_law.options() == RLawOptions()
    assert scenario.divergence.bounds() == DivergenceBounds()
    drake_defaults = SimulatorConfig()
    for field in drake_defaults.__fields__:
        assert getattr(scenario.simulator, field.name) == getattr(drake_defaults, field.name)
    parameters = {field.name: field.default for field in dataclasses.fields(SDDREParameters)}
    for name in ("rho1", "gain_mode", "riccati_weight", "derivative_time_constant",
                 "riccati_form"):
        assert getattr(scenario.controller, name) == parameters[name], name
    assert scenario.t_final == parameters["t_final"]
    pd_type = inspect.signature(PDTypeRule).parameters
    assert scenario.learning.lookahead_samples == pd_type["lookahead"].default
    assert scenario.learning.q_filter_cutoff == pd_type["cutoff_hz"].default


def test_tunables_are_derived_from_the_schema():
    """The former list, the Riccati form added with the eigenvector form, the bench's
    sampling draws (a Monte Carlo over seeds on one diagram) and the model-based rules'
    constants (their model loop is built once, on the first switch to one), and the arm
    sizing's bandwidth and damping ratio (they only change Q, R0 and F)."""
    sampling = {f"bench.{name}" for name in ("mean_interval", "trial_spread", "step_spread",
                                             "min_interval", "max_interval", "seed")}
    model_based = {f"learning.{name}" for name in (
        "lifted_node_step", "norm_position_weight", "norm_velocity_weight",
        "norm_input_weight", "newton_step", "lifted_linearization")}
    expected = ({resolve_setting(name) for name in FORMER_TUNABLES}
                | {"controller.riccati_form", "controller.bandwidth",
                   "controller.damping_ratio"} | sampling | model_based)
    assert expected == tunable_settings()
    for structural in ("controller.kind", "controller.sample_period",
                       "controller.factor_rate", "model.file",
                       "simulator.accuracy", "t_final", "motion.target",
                       "bench.samples", "bench.sample_tick", "bench.actuator"):
        assert structural not in tunable_settings()


def test_short_names_are_unique_and_complete():
    aliases = setting_aliases()
    assert set(aliases.values()) <= set(load_scenario("regulation").settings())
    for path in load_scenario("regulation").settings():
        leaf = path.rpartition(".")[2]
        if leaf not in ("kind", "rule", "law"):
            assert aliases.get(leaf) == path, path
    # a choice is reached by its group's name, not by its own leaf
    assert {"controller": "controller.kind", "learning": "learning.rule",
            "r_law": "r_law.law"}.items() <= aliases.items()
    assert not {"kind", "rule", "law"} & set(aliases)


@pytest.mark.parametrize(("text", "message"), [
    ("rho1", "--set takes KEY=VALUE, got 'rho1'"),
    ("=1.5", "--set takes KEY=VALUE, got '=1.5'"),
    ("rho2=1", "unknown setting 'rho2'"),
    ("rho1=[1, 2",
     "--set rho1=[1, 2 is not valid YAML (expected ',' or ']', but got '<stream end>')"),
])
def test_a_bad_override_names_the_problem(text, message):
    with pytest.raises(ScenarioError) as raised:
        parse_override(text)
    assert str(raised.value) == message


def test_an_override_parses_its_value_as_yaml():
    assert parse_override(" rho1 = 1.5") == ("rho1", 1.5)
    assert parse_override("controller.Q=[1, 2]") == ("controller.Q", [1, 2])
    assert parse_override("learning=none") == ("learning", "none")


@pytest.mark.parametrize("name", [name for name in scenario_names() if load_series(name) is None])
def test_a_scenario_round_trips_through_its_settings(name):
    """Loading a scenario with its own settings as overrides gives them back, as does its
    summary.json config (nested, JSON)."""
    scenario = load_scenario(name)
    assert load_scenario(name, scenario.settings()).settings() == scenario.settings()
    config = json.loads(json.dumps(scenario.as_config()))
    assert config["controller"]["r0"] == scenario.controller.resolved_r0()
    config["controller"]["F"] = scenario.controller.F  # as_config resolves F; keep it unset
    assert load_scenario(name, config).settings() == scenario.settings() | {
        "controller.r0": scenario.controller.resolved_r0(),
        "controller.rho2_bar": scenario.controller.resolved_rho2_bar()}


def test_a_flat_scenario_file_loads_like_the_nested_one(tmp_path, monkeypatch):
    (tmp_path / "nested.yaml").write_text(
        "trials: 3\ncontroller:\n  kind: pd\n  Kp: [1, 1, 1]\n  Kd: [2, 2, 2]\n"
        "learning: {rule: none}\nmotion:\n  start: [0.7, 0.0, 0.7]\n  target: [0.0, -0.4, 0.3]\n"
        "simulator: {accuracy: 1.0e-5}\n")
    (tmp_path / "flat.yaml").write_text(
        "trials: 3\ncontroller: pd\nKp: [1, 1, 1]\nKd: [2, 2, 2]\nlearning: none\n"
        "start: [0.7, 0.0, 0.7]\ntarget: [0.0, -0.4, 0.3]\naccuracy: 1.0e-5\n")
    (tmp_path / "child.yaml").write_text("base: nested\nrho1: 3.0\nsimulator.accuracy: 1.0e-6\n")
    monkeypatch.setattr(scenario_loading, "SCENARIO_DIRECTORY", tmp_path)
    nested, flat = load_scenario("nested").settings(), load_scenario("flat").settings()
    assert nested == flat | {"name": "nested"}
    assert nested["controller.kind"] == "pd" and nested["simulator.accuracy"] == 1e-5
    child = load_scenario("child").settings()
    assert child == nested | {"name": "child", "controller.rho1": 3.0,
                              "simulator.accuracy": 1e-6}


@pytest.mark.parametrize(("overrides", "message"), [
    ({"controller": {"gain": 1}}, "unknown setting 'controller.gain'"),
    ({"simulator.accurracy": 1e-5}, "unknown setting 'simulator.accurracy'"),
    ({"controller.kind": "lqr"},
     "controller.kind must be one of sddre, pd, inverse_dynamics; got 'lqr'"),
    ({"learning": "ilc"}, "learning.rule must be one of regulation, tracking, pd_type, "
                          "norm_optimal, newton, none"),
    ({"simulator.max_step_size": 0.0}, "simulator.max_step_size must be > 0"),
    ({"divergence.max_abs_torque": -1.0}, "divergence.max_abs_torque must be > 0"),
    ({"simulator.integration_scheme": "rk9"}, "simulator.integration_scheme must be one of"),
])
def test_bad_settings_name_their_path(overrides, message):
    with pytest.raises(ScenarioError, match=message.replace("(", r"\(").replace(")", r"\)")):
        load_scenario("regulation", overrides)


def test_the_simulator_group_reaches_the_trial_runner():
    from drake_sdre.experiments.build import build_experiment

    experiment = build_experiment(load_scenario(
        "regulation", {"trials": 1, "simulator": {"integration_scheme": "runge_kutta5",
                                                  "accuracy": 1e-6}}))
    config = experiment.runner.simulator_config
    assert (config.integration_scheme, config.accuracy) == ("runge_kutta5", 1e-6)


def test_every_setting_the_readme_names_loads():
    """Each ``--set``/``--param`` README and the docs show names a setting and loads on regulation
    (placeholders such as KEY=VALUE and r_law=... aside)."""
    root = Path(__file__).resolve().parents[1]
    text = "\n".join(path.read_text() for path in [root / "README.md",
                                                   *sorted((root / "docs").rglob("*.md"))])
    found = re.findall(r"--(set|param)\s+([A-Za-z_][\w.]*)=(\{[^}]*\}|[^\s`]+)", text)
    checked = 0
    for option, key, value in found:
        if value in ("VALUE", "...") or key == "KEY":
            continue
        if "$" in value:  # a shell variable (the arm's folder): the setting's name must load
            resolve_setting(key)
            continue
        if value.endswith("]") and value.count("[") < value.count("]"):
            value = value[:-1]  # "[--set riccati_weight=nominal]": the optional part's bracket
        if option == "param":
            key, values = parse_param(f"{key}={value}")
        else:
            key, parsed = parse_override(f"{key}={value}")
            values = [parsed]
        for parsed in values:
            load_scenario("regulation", {key: parsed})
            checked += 1
    assert checked >= 15


@pytest.mark.parametrize(("override", "message"), [
    ({"trials": True}, "trials must be a whole number, got True"),
    ({"trials": 2.0}, "trials must be a whole number, got 2.0"),
    ({"trials": "1e400"}, "trials must be a whole number, got '1e400'"),
    ({"rho1": "abc"}, "controller.rho1 must be a number, got 'abc'"),
    ({"rho1": False}, "controller.rho1 must be a number, got False"),
    ({"description": 5}, "description must be text, got 5"),
    ({"model.strict": 1}, "model.strict must be true or false, got 1"),
    ({"rho1": "x" * 100}, "controller.rho1 must be a number, got '" + "x" * 56 + "..."),
    ({"rho1": "x" * 58}, "controller.rho1 must be a number, got '" + "x" * 58 + "'"),
    ({"rho1": "x" * 59}, "controller.rho1 must be a number, got '" + "x" * 56 + "..."),
])
def test_a_scalar_setting_of_another_type_is_refused_by_its_path(override, message):
    with pytest.raises(ScenarioError) as raised:
        scenario_loading.load_scenario("vp_pendulum", override)
    assert str(raised.value) == message


def test_a_number_given_as_text_that_reads_as_one_is_taken():
    """YAML 1.1 reads 1e-3 as text; Drake's typed loader reads it as the number."""
    loaded = scenario_loading.load_scenario("vp_pendulum", {"rho1": "1e-3", "trials": "3",
                                                           "t_final": 2})
    assert (loaded.controller.rho1, loaded.trials, loaded.t_final) == (1e-3, 3, 2.0)


@pytest.mark.parametrize(("document", "message"), [
    ("series: vp_pendulum\nvariants: {a: 1}\n",
     "variants must be a list of at least one variant"),
    ("series: vp_pendulum\nvariants: [{label: a, sett: {}}]\n",
     "variant 1 has unknown key 'sett' (a variant has label, base, set)"),
    ("series: vp_pendulum\nvariants: [{label: ' '}]\n", "variant 1 needs a label (text)"),
    ("series: vp_pendulum\nvariants: [{label: 3}]\n", "variant 1 needs a label (text)"),
    ("series: vp_pendulum\nvariants: [{label: a}, {label: b, base: [x]}]\n",
     "variant 'b': base must name a scenario"),
    ("series: vp_pendulum\nvariants: [{label: a, set: [1]}]\n",
     "variant 'a': set must be a mapping of settings"),
    ("series: vp_pendulum\nvariants: [{label: 'a/b'}, {label: c}, {label: 'a b'}]\n",
     "variants 'a/b' and 'a b' would share the folder 'a_b'; give them distinct labels"),
    ("series: 5\nvariants: [{label: a}]\n", "series must name the base scenario, got 5"),
    ("series: vp_pendulum\n", "give either variants, or parameter and values"),
    ("series: vp_pendulum\nvalues: [1]\n", "parameter must name a setting"),
    ("series: vp_pendulum\nparameter: rho1\n", "values must be a list of at least one value"),
    ("series: vp_pendulum\nparameter: rho1\nvalues: []\n",
     "values must be a list of at least one value"),
    ("series: vp_pendulum\nparameter: rho1\nvalues: [[1, 2], [1, 2]]\n",
     "values repeat a value"),
    ("series: vp_pendulum\ntable: trials\nlabel: x\nvariants: [{label: a}]\n",
     "unknown key 'label' (a series has description, parameter, series, table, values, "
     "variants)"),
])
def test_a_series_that_is_not_one_is_refused_by_name(tmp_path, document, message):
    path = tmp_path / "mine.yaml"
    path.write_text(document)
    with pytest.raises(ScenarioError) as raised:
        series.load_series(str(path))
    assert str(raised.value) == f"series {str(path)!r}: {message}"


def test_a_series_at_its_edges_loads(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text("series: vp_pendulum\ndescription: d\ntable: first_last\nvariants:\n"
                    "  - {label: 'a b'}\n  - {label: 'a-b', base: regulation, set: {rho1: 2}}\n")
    base, variants = series.load_series(str(path))
    assert base == "vp_pendulum"
    assert [(v.label, v.base, v.overrides) for v in variants] == [
        ("a b", "vp_pendulum", {}), ("a-b", "regulation", {"rho1": 2})]
    assert series.load_series_layout(str(path)) == "first_last"
    path.write_text("series: vp_pendulum\nparameter: rho1\nvalues: [1, 1.5]\n")
    assert series.series_parameter(str(path)) == ("rho1", [1, 1.5])
    assert series.series_parameter("vp_pendulum") is None
