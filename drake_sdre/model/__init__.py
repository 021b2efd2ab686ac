"""Layer 1, model: the robot as the controller and the simulation see it.

Model files and Drake's package (``model_files``; the files themselves ship in
``drake_sdre/models/``), the one loader of robot descriptions as they ship
(``model_loading``, ``mesh_cache``), the dynamics M, C, g, D_f and the SDC form
(``dynamics``), the kinematic tree read from the plant and its compiled kernels
(``kinematic_tree``, ``tree_kernels``), the 3-DoF arm's closed-form kinematics
(``kinematics``), inverse kinematics and Cartesian paths (``inverse_kinematics``,
``cartesian_path``), and the VP bench's hardware and sample timing (``vp_hardware``,
``sample_timing``).

May import: core.
"""
