"""The built-in experiments (imported by :func:`locomotor.experiments.registry.experiments`)."""

from locomotor.experiments import (
    climb_learn,
    climb_stairs,
    climb_test,
    hexapod_cpg,
    mb_readout,
    sns_joint,
    sns_proprioception,
    sns_strain_filter,
    sns_walk,
    walknet,
    walknet_compare,
)
from locomotor.experiments.registry import Experiment, register

# What each run writes (``--overwrite`` removes only these; see Experiment.outputs).
_RUN = ("config.json", "metrics.json")
_WALK = (*_RUN, "model.xml", "timeseries.npz", "stepping_diagram.png", "video.mp4")
_CLIMB = (*_RUN, "trials.jsonl", "trajectories.png", "joint_traces.png")

register(
    Experiment(
        id="hexapod-cpg-v1",
        description="Phase-locked CPG walker on flat ground (fly or drosophibot; tripod, "
        "tetrapod or wave gait)",
        default_config=hexapod_cpg.HexapodCpgConfig(),
        run=hexapod_cpg.run,
        outputs=(*_WALK, "joint_traces.png", "com_path.png", "attitude.png"),
    )
)
register(
    Experiment(
        id="hexapod-cpg-step-v1",
        description="The unadapted CPG walker facing a single step (default 0.9 mm for the fly)",
        default_config=hexapod_cpg.HexapodCpgStepConfig(),
        run=hexapod_cpg.run,
        outputs=(*_WALK, "joint_traces.png", "com_path.png", "attitude.png"),
    )
)
register(
    Experiment(
        id="mb-readout-v1",
        description="Mushroom-body reservoir: LMS read-outs of Arena 2017 figs. 3 and 4",
        default_config=mb_readout.MbReadoutConfig(),
        run=mb_readout.run,
        outputs=(*_RUN, "readout_fig3.npz", "readout_fig4.npz", "windows.npz",
                 "mse.png", "target_vs_output.png", "raster.png", "interpolation.png"),
    )
)
register(
    Experiment(
        id="walknet-v1",
        description="Decentralized spiking Walknet on the fly: sensor-driven Izhikevich leg "
        "networks, coordination rules and attitude control switchable",
        default_config=walknet.WalknetConfig(),
        run=walknet.run,
        outputs=(*_WALK, "events.json", "attitude.png", "leg_phases.png"),
    )
)
register(
    Experiment(
        id="walknet-compare-v1",
        description="Walknet: coordination rules off vs on under pushes, attitude control off "
        "vs on over uneven terrain (same start and seed)",
        default_config=walknet_compare.WalknetCompareConfig(),
        run=walknet_compare.run,
        outputs=(*_RUN, *(f"{arm}_events.json" for arm in walknet_compare.ARMS),
                 "rules_comparison.png", "attitude_comparison.png"),
    )
)
register(
    Experiment(
        id="sns-strain-filter-v1",
        description="Drosophibot campaniform-sensilla filter (eq. 6, fig. 7): trapezoidal loads "
        "of increasing loading rate; peak encodes the rate, constant load adapts away",
        default_config=sns_strain_filter.SnsStrainFilterConfig(),
        run=sns_strain_filter.run,
        outputs=(*_RUN, "traces.npz", "strain_responses.png", "peak_vs_loading_rate.png"),
    )
)
register(
    Experiment(
        id="sns-proprioception-v1",
        description="Drosophibot 4-population joint proprioception (figs. 6, 12): ramp-and-hold "
        "extension/flexion at two speeds, each population a rectifier of its own quantity; "
        "selectivity measured on 15 s of walking",
        default_config=sns_proprioception.SnsProprioceptionConfig(),
        run=sns_proprioception.run,
        outputs=(*_RUN, "traces.npz", "proprioception.png"),
    )
)
register(
    Experiment(
        id="sns-joint-response-v1",
        description="Drosophibot FTi joint (servo + parallel spring) driven by its MN pair: "
        "brief, sparse and tonic flex commands (paper fig. 5)",
        default_config=sns_joint.SnsJointConfig(),
        run=sns_joint.run,
        outputs=(*_RUN, "traces.npz", "joint_response.png", "joint_response_commands.png"),
    )
)
register(
    Experiment(
        id="sns-walk-v1",
        description="Drosophibot walker (synthetic nervous system): walk with descending "
        "translation / rotation commands; speed, period, TCS, per-leg FTi and load patterns",
        default_config=sns_walk.SnsWalkConfig(),
        run=sns_walk.run,
        outputs=(*_WALK, "wiring.txt", "com_path.png", "joint_traces.png",
                 "load_and_strain.png"),
    )
)
register(
    Experiment(
        id="climb-learn-v1",
        description="Motor-skill learning on the fly: RFG search of the three climbing phases "
        "over a campaign of trials on one step, logged and resumable",
        default_config=climb_learn.ClimbLearnConfig(),
        run=climb_learn.run,
        outputs=(*_RUN, "trials.jsonl", "reward_distribution.png", "best_profiles.png",
                 "memory/memory.json", "memory/readout.npz"),
        resumes_from="trials.jsonl",
    )
)
register(
    Experiment(
        id="climb-test-v1",
        description="The fly climbs a step with a learned memory (memory=DIR) or unadapted "
        "(memory=none): randomised trials, success rate, COM and leg-tip trajectories",
        default_config=climb_test.ClimbTestConfig(),
        run=climb_test.run,
        outputs=_CLIMB,
    )
)
register(
    Experiment(
        id="climb-stairs-v1",
        description="The fly climbs stairs of 1.3, 1.1 and 0.9 mm with a learned memory "
        "(memory=DIR): randomised trials, stairs climbed, trajectories",
        default_config=climb_stairs.ClimbStairsConfig(),
        run=climb_stairs.run,
        outputs=_CLIMB,
    )
)
