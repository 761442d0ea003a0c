"""The built-in experiments, as data (registered by :mod:`locomotor.experiments.registry`).

Each entry names its config class and run function by entry point; nothing here imports an
experiment, so listing them costs no import of MuJoCo, numba or the models.
"""

from locomotor.experiments.spec import DEFAULT_OUTPUTS, ExperimentSpec

# What each run writes (``--overwrite`` removes only these; see ExperimentSpec.outputs).
_RUN = DEFAULT_OUTPUTS
_WALK = (*_RUN, "model.xml", "timeseries.npz", "stepping_diagram.png", "video.mp4")
_CLIMB = (*_RUN, "trials.jsonl", "trajectories.png", "joint_traces.png")
# The arms of walknet-compare-v1 (walknet_compare.ARMS; a test checks they agree).
_WALKNET_COMPARE_ARMS = ("rules_off", "rules_on", "attitude_off", "attitude_on")


BUILT_IN: tuple[ExperimentSpec, ...] = (
    ExperimentSpec(
        id="hexapod-cpg-v1",
        description="Phase-locked CPG walker on flat ground (fly, fly-nmf or drosophibot; tripod, "
        "tetrapod or wave gait)",
        config="locomotor.experiments.hexapod_cpg:HexapodCpgConfig",
        run="locomotor.experiments.hexapod_cpg:run",
        evaluate="locomotor.experiments.hexapod_cpg:evaluate",
        metrics="locomotor.analysis.cpg_walk:HexapodCpgMetrics",
        outputs=(*_WALK, "joint_traces.png", "com_path.png", "attitude.png"),
    ),
    ExperimentSpec(
        id="hexapod-cpg-step-v1",
        description="The unadapted CPG walker facing a single step (default 0.9 mm for the fly)",
        config="locomotor.experiments.hexapod_cpg:HexapodCpgStepConfig",
        run="locomotor.experiments.hexapod_cpg:run",
        evaluate="locomotor.experiments.hexapod_cpg:evaluate",
        metrics="locomotor.analysis.cpg_walk:HexapodCpgStepMetrics",
        outputs=(*_WALK, "joint_traces.png", "com_path.png", "attitude.png"),
    ),
    ExperimentSpec(
        id="mb-readout-v1",
        description="Mushroom-body reservoir: LMS read-outs of Arena 2017 figs. 3 and 4",
        config="locomotor.experiments.mb_readout:MbReadoutConfig",
        run="locomotor.experiments.mb_readout:run",
        evaluate="locomotor.experiments.mb_readout:evaluate",
        metrics="locomotor.analysis.readout:MbReadoutMetrics",
        outputs=(*_RUN, "readout_fig3.npz", "readout_fig4.npz", "windows.npz",
                 "mse.png", "target_vs_output.png", "raster.png", "interpolation.png"),
    ),
    ExperimentSpec(
        id="walknet-v1",
        description="Decentralized spiking Walknet on the fly: sensor-driven Izhikevich leg "
        "networks, coordination rules and attitude control switchable",
        config="locomotor.experiments.walknet:WalknetConfig",
        run="locomotor.experiments.walknet:run",
        evaluate="locomotor.experiments.walknet:evaluate",
        metrics="locomotor.analysis.walknet_metrics:WalknetMetrics",
        outputs=(*_WALK, "events.json", "attitude.png", "leg_phases.png"),
    ),
    ExperimentSpec(
        id="walknet-compare-v1",
        description="Walknet: coordination rules off vs on under pushes, attitude control off "
        "vs on over uneven terrain (same start and seed)",
        config="locomotor.experiments.walknet_compare:WalknetCompareConfig",
        run="locomotor.experiments.walknet_compare:run",
        evaluate="locomotor.experiments.walknet_compare:evaluate",
        metrics="locomotor.analysis.walknet_compare_metrics:WalknetCompareMetrics",
        outputs=(*_RUN, *(f"{arm}_events.json" for arm in _WALKNET_COMPARE_ARMS),
                 "rules_comparison.png", "attitude_comparison.png"),
    ),
    ExperimentSpec(
        id="sns-strain-filter-v1",
        description="Drosophibot campaniform-sensilla filter (eq. 6, fig. 7): trapezoidal loads "
        "of increasing loading rate; peak encodes the rate, constant load adapts away",
        config="locomotor.experiments.sns_strain_filter:SnsStrainFilterConfig",
        run="locomotor.experiments.sns_strain_filter:run",
        evaluate="locomotor.experiments.sns_strain_filter:evaluate",
        metrics="locomotor.analysis.strain_filter:StrainFilterMetrics",
        outputs=(*_RUN, "traces.npz", "strain_responses.png", "peak_vs_loading_rate.png"),
    ),
    ExperimentSpec(
        id="sns-proprioception-v1",
        description="Drosophibot 4-population joint proprioception (figs. 6, 12): ramp-and-hold "
        "extension/flexion at two speeds, each population a rectifier of its own quantity; "
        "selectivity measured on 15 s of walking",
        config="locomotor.experiments.sns_proprioception:SnsProprioceptionConfig",
        run="locomotor.experiments.sns_proprioception:run",
        evaluate="locomotor.experiments.sns_proprioception:evaluate",
        metrics="locomotor.analysis.proprioception:ProprioceptionMetrics",
        outputs=(*_RUN, "traces.npz", "proprioception.png"),
    ),
    ExperimentSpec(
        id="sns-joint-response-v1",
        description="Drosophibot FTi joint (servo + parallel spring) driven by its MN pair: "
        "brief, sparse and tonic flex commands (paper fig. 5)",
        config="locomotor.experiments.sns_joint:SnsJointConfig",
        run="locomotor.experiments.sns_joint:run",
        evaluate="locomotor.experiments.sns_joint:evaluate",
        metrics="locomotor.analysis.joint_response:SnsJointMetrics",
        outputs=(*_RUN, "traces.npz", "joint_response.png", "joint_response_commands.png"),
    ),
    ExperimentSpec(
        id="sns-walk-v1",
        description="Drosophibot walker (synthetic nervous system): walk with descending "
        "translation / rotation commands; speed, period, TCS, per-leg FTi and load patterns",
        config="locomotor.experiments.sns_walk:SnsWalkConfig",
        run="locomotor.experiments.sns_walk:run",
        evaluate="locomotor.experiments.sns_walk:evaluate",
        metrics="locomotor.analysis.sns_walk_metrics:SnsWalkMetrics",
        outputs=(*_WALK, "wiring.txt", "com_path.png", "joint_traces.png",
                 "load_and_strain.png"),
    ),
    ExperimentSpec(
        id="climb-learn-v1",
        description="Motor-skill learning on the fly: RFG search of the three climbing phases "
        "over a campaign of trials on one step, logged and resumable",
        config="locomotor.experiments.climb_learn:ClimbLearnConfig",
        run="locomotor.experiments.climb_learn:run",
        evaluate="locomotor.experiments.climb_learn:evaluate",
        metrics="locomotor.analysis.climb_metrics:ClimbLearnMetrics",
        outputs=(*_RUN, "trials.jsonl", "reward_distribution.png", "best_profiles.png",
                 "memory/memory.json", "memory/readout.npz"),
        resumes_from="trials.jsonl",
    ),
    ExperimentSpec(
        id="climb-test-v1",
        description="The fly climbs a step with a learned memory (memory=DIR) or unadapted "
        "(memory=none): randomised trials, success rate, COM and leg-tip trajectories",
        config="locomotor.experiments.climb_test:ClimbTestConfig",
        run="locomotor.experiments.climb_test:run",
        evaluate="locomotor.experiments.climb_test:evaluate",
        metrics="locomotor.analysis.climb_metrics:ClimbTestMetrics",
        outputs=_CLIMB,
    ),
    ExperimentSpec(
        id="climb-stairs-v1",
        description="The fly climbs stairs of 1.3, 1.1 and 0.9 mm with a learned memory "
        "(memory=DIR): randomised trials, stairs climbed, trajectories",
        config="locomotor.experiments.climb_stairs:ClimbStairsConfig",
        run="locomotor.experiments.climb_stairs:run",
        evaluate="locomotor.experiments.climb_stairs:evaluate",
        metrics="locomotor.analysis.climb_metrics:ClimbStairsMetrics",
        outputs=_CLIMB,
    ),
    ExperimentSpec(
        id="hopper-sweep-v1",
        description="Open-loop hopper: hip frequency swept 2.3-3.2 Hz; forward, backward, "
        "period-k and chaotic hopping from the stride return map and a twin-run Lyapunov "
        "exponent",
        config="locomotor.experiments.hopper_sweep:HopperSweepConfig",
        run="locomotor.experiments.hopper_sweep:run",
        evaluate="locomotor.experiments.hopper_sweep:evaluate",
        metrics="locomotor.experiments.hopper_sweep:HopperSweepMetrics",
        outputs=(*_RUN, "strides.npz", "bifurcation.png", "timeseries.png"),
    ),
    ExperimentSpec(
        id="hopper-qlearn-v1",
        description="Hopper over random blocks: Q-learning of the hip frequency of each leg "
        "step from a delayed reward (or random search); resumable trial log",
        config="locomotor.experiments.hopper_qlearn:HopperQLearnConfig",
        run="locomotor.experiments.hopper_qlearn:run",
        evaluate="locomotor.experiments.hopper_qlearn:evaluate",
        metrics="locomotor.experiments.hopper_qlearn:HopperQLearnMetrics",
        outputs=(*_RUN, "trials.jsonl", "q_table.npz", "best_sequence.json",
                 "learning_curve.png", "policy_tiles.png"),
        resumes_from="trials.jsonl",
    ),
    ExperimentSpec(
        id="hopper-replay-v1",
        description="Replay a learned hopper frequency sequence over its terrain (with a video)",
        config="locomotor.experiments.hopper_replay:HopperReplayConfig",
        run="locomotor.experiments.hopper_replay:run",
        evaluate="locomotor.experiments.hopper_replay:evaluate",
        metrics="locomotor.experiments.hopper_replay:HopperReplayMetrics",
        outputs=(*_RUN, "trace.npz", "replay.png", "video.mp4"),
    ),
    ExperimentSpec(
        id="cat-walk-v1",
        description="Muscle-driven cat (Hill-type MuJoCo muscles) under its spinal controller: "
        "Matsuoka rhythm generators, pattern formation and muscle reflexes, on flat ground, "
        "grass or a slope",
        config="locomotor.experiments.cat_walk:CatWalkConfig",
        run="locomotor.experiments.cat_walk:run",
        evaluate="locomotor.experiments.cat_walk:evaluate",
        metrics="locomotor.analysis.cat_walk_metrics:CatWalkMetrics",
        outputs=(*_WALK, "cpg_signals.png", "muscle_phases.png"),
    ),
    ExperimentSpec(
        id="cat-grounds-v1",
        description="The cat's spinal controller walked on flat ground, grass and 20-degree "
        "slopes up and down, with the same parameters and seed: each ground's walk and a "
        "robustness score over all of them",
        config="locomotor.experiments.cat_grounds:CatGroundsConfig",
        run="locomotor.experiments.cat_grounds:run",
        evaluate="locomotor.experiments.cat_grounds:evaluate",
        metrics="locomotor.analysis.cat_grounds_metrics:CatGroundsMetrics",
        outputs=_RUN,
    ),
    ExperimentSpec(
        id="cat-obstacle-v1",
        description="The walking cat perceives an obstacle dropped in its way: head depth "
        "camera, dynamic-density growing neural gas attention, affordance (obstacle box, "
        "safe footholds) and the perception latency",
        config="locomotor.experiments.cat_obstacle:CatObstacleConfig",
        run="locomotor.experiments.cat_obstacle:run",
        evaluate="locomotor.experiments.cat_obstacle:evaluate",
        metrics="locomotor.analysis.cat_obstacle_metrics:CatObstacleMetrics",
        outputs=(*_RUN, "perception.npz", "affordance.png", "attention.png"),
    ),
    ExperimentSpec(
        id="cat-obstacle-trials-v1",
        description="Randomised trials of the walking cat meeting a sudden obstacle (random "
        "size within the paper's, offset, distance, drop time; movement commands off): "
        "successes, perception latency, stumbles and falls; resumable trial log",
        config="locomotor.experiments.cat_obstacle_trials:CatObstacleTrialsConfig",
        run="locomotor.experiments.cat_obstacle_trials:run",
        evaluate="locomotor.experiments.cat_obstacle_trials:evaluate",
        metrics="locomotor.analysis.cat_obstacle_trials_metrics:CatObstacleTrialsMetrics",
        outputs=(*_RUN, "trials.jsonl", "trials.png"),
        resumes_from="trials.jsonl",
    ),
    ExperimentSpec(
        id="quadruped-turning-v1",
        description="Running quadruped (one servo and a passive elastic knee per leg): "
        "turning rate against each of the eight oscillator motor variables (fig. 2.7d)",
        config="locomotor.experiments.quadruped_turning:QuadrupedTurningConfig",
        run="locomotor.experiments.quadruped_turning:run",
        evaluate="locomotor.experiments.quadruped_turning:evaluate",
        metrics="locomotor.experiments.quadruped_turning:QuadrupedTurningMetrics",
        outputs=(*_RUN, "turning.png"),
    ),
    ExperimentSpec(
        id="quadruped-hebbian-v1",
        description="Running quadruped with a forward camera: babbling with covariance "
        "Hebbian learning of motor, optical-flow, intensity and reward neurons, then "
        "following a moving bin (fig. 2.7a-c), against shuffled weights",
        config="locomotor.experiments.quadruped_hebbian:QuadrupedHebbianConfig",
        run="locomotor.experiments.quadruped_hebbian:run",
        evaluate="locomotor.experiments.quadruped_hebbian:evaluate",
        metrics="locomotor.experiments.quadruped_hebbian:QuadrupedHebbianMetrics",
        outputs=(*_RUN, "weights.npz", "weights.png", "bearing.png", "paths.png",
                 "video.mp4"),
    ),
)
"""Every built-in experiment's registration record."""
