"""The climbing figures and trace: columns named by the body, panels, phases and outlines.

Synthetic traces of a four-legged body (legs ``L1``, ``R1``, ``L2``, ``R2``) show that the
figures take their legs and joints from the trace, not from the hexapod's names.
"""

from __future__ import annotations

import numpy as np
import pytest

from locomotor.analysis.climb_plots import (
    left_leg_joints,
    phase_spans,
    plot_best_profiles,
    plot_climb_joint_traces,
    plot_reward_distribution,
    plot_trajectories,
    step_outline,
)
from locomotor.analysis.climb_trace import ClimbTrace
from locomotor.analysis.plots import plot_joint_traces
from locomotor.learn.climbing import PARAMETER_NAMES

LEGS = ("L1", "R1", "L2", "R2")
JOINTS = tuple(f"{leg}_{joint}" for leg in LEGS for joint in ("hip", "knee"))


def _trace(n=40):
    """Phases 0, 1, 2, 3 in four equal blocks; leg k's foot at x = k, z = 0.1 k."""
    t = 5.0 + 0.01 * np.arange(n)
    phase = np.repeat([0, 1, 2, 3], n // 4)
    com = np.column_stack([np.linspace(0, 1e-3, n), np.zeros(n), np.full(n, 2e-3)])
    feet = [np.column_stack([np.full(n, k), np.zeros(n), np.full(n, 0.1 * k)])
            for k in range(len(LEGS))]
    joints = np.column_stack([np.full(n, 0.01 * j) for j in range(len(JOINTS))])
    rows = [np.concatenate([[t[i], phase[i]], com[i], *(f[i] for f in feet), joints[i]])
            for i in range(n)]
    return ClimbTrace.of_rows(rows, LEGS, JOINTS)


def test_a_trace_names_its_columns_by_the_bodys_legs_and_joints():
    trace = _trace()
    assert trace.time[0] == 5.0 and trace.com.shape == (40, 3)
    assert np.all(trace.foot("L2") == [2.0, 0.0, 0.2])
    assert np.all(trace.joint("R1_knee") == 0.01 * JOINTS.index("R1_knee"))
    with pytest.raises(ValueError, match="rows of 30 values: expected 25 for 4 legs and 8 joints"):
        ClimbTrace.of_rows([np.zeros(30)], LEGS, JOINTS)
    assert ClimbTrace.of_rows([], LEGS, JOINTS).joints.shape == (0, 8)


def test_the_phases_are_spanned_from_the_traces_start():
    spans = phase_spans(_trace())
    assert spans == [("phase 1", pytest.approx(0.10), pytest.approx(0.19)),
                     ("phase 2", pytest.approx(0.20), pytest.approx(0.29)),
                     ("phase 3", pytest.approx(0.30), pytest.approx(0.39))]
    second_stair = ClimbTrace.of_rows([np.r_[0.0, 5.0, np.zeros(3 + 12 + 8)]], LEGS, JOINTS)
    assert [label for label, *_ in phase_spans(second_stair)] == ["phase 1"]  # 5 = stair 2


def test_the_joint_traces_are_one_column_per_left_leg_one_row_per_joint(tmp_path):
    trace = _trace()
    assert left_leg_joints(trace) == ["L1_hip", "L2_hip", "L1_knee", "L2_knee"]
    figure = plot_climb_joint_traces(trace, "trial 0", tmp_path / "joints.png")
    assert (tmp_path / "joints.png").stat().st_size > 0
    axes = [ax for ax in figure.axes if ax.get_visible()]
    assert [ax.get_title() for ax in axes] == ["L1_hip", "L2_hip", "L1_knee", "L2_knee"]
    line = axes[2].get_lines()[0]  # L1_knee in degrees, time from the start
    assert np.allclose(line.get_ydata(), np.degrees(0.01 * JOINTS.index("L1_knee")))
    assert line.get_xdata()[0] == 0.0
    assert len(axes[0].patches) + len(axes[0].collections) == 3  # one span per phase
    assert figure.get_suptitle() == "trial 0: joint angles (deg)"
    with pytest.raises(ValueError, match="expected left legs"):
        left_leg_joints(ClimbTrace.of_rows([np.zeros(5 + 3 + 1)], ("front",), ("front_hip",)))


def test_the_shared_joint_traces_shade_spans_only_when_asked():
    times, angles = np.linspace(0, 1, 11), np.zeros((11, 2))
    plain = plot_joint_traces(times, angles, ["a", "b"])
    shaded = plot_joint_traces(times, angles, ["a", "b"], spans=[("x", 0.2, 0.4)], title="T")

    def spans(figure):
        return [len(ax.patches) + len(ax.collections) for ax in figure.axes]

    assert spans(plain) == [0, 0] and spans(shaded) == [1, 1]
    assert shaded.get_suptitle() == "T" and plain.get_suptitle() == ""
    assert [t.get_text() for t in shaded.axes[0].get_legend().get_texts()] == ["measured", "x"]


def test_the_trajectories_draw_every_leg_of_the_body_and_a_star_per_phase_end(tmp_path):
    trace = _trace()
    figure = plot_trajectories(trace, [0.0, 1e-3], [0.0, 1e-3], "t", tmp_path / "xz.png")
    lines = {line.get_label(): line for line in figure.axes[0].get_lines()}
    assert set(LEGS) < set(lines)
    assert np.allclose(lines["L2"].get_xdata(), 2e3) and np.allclose(lines["L2"].get_ydata(),
                                                                      0.2e3)
    stars = lines["phase done"]
    assert np.allclose(stars.get_xdata(), trace.com[[10, 20, 30], 0] * 1e3)  # three phase ends


def _record(index, rewards, climbed=False, total=0.0):
    return {"trial": index, "events": [{"reward": r} for r in rewards], "climbed": climbed,
            "cumulative_reward": total}


def test_the_reward_distribution_marks_each_climb(tmp_path):
    records = [_record(0, [0.0, 0.5]), _record(1, [0.2, 0.4, 0.6], True, 1.2), _record(2, [])]
    figure = plot_reward_distribution(records, 0.9e-3, tmp_path / "rewards.png")
    ax = figure.axes[0]
    means = [line.get_ydata()[0] for line in ax.get_lines() if line.get_marker() == "o"]
    assert means == pytest.approx([0.25, 0.4, 0.0])
    stars = [line for line in ax.get_lines() if line.get_marker() == "*"]
    assert len(stars) == 1 and stars[0].get_ydata()[0] == 1.2
    assert ax.get_title() == "climb-learn-v1, step 0.9 mm"


def test_the_best_profiles_end_at_the_accepted_values_beside_the_memorys(tmp_path):
    accepted = {"1": [0.1, 0.2, 0.3, 0.4], "2": [0.5, 0.6], "3": [0.7, 0.8, 0.9, 1.0]}
    moves = np.tile(np.linspace(0, 1, 100)[:, None], (1, 10))
    figure = plot_best_profiles(accepted, PARAMETER_NAMES, moves, tmp_path / "best.png")
    assert [ax.get_title() for ax in figure.axes] == ["phase 1", "phase 2", "phase 3"]
    solid = [line for line in figure.axes[1].get_lines() if line.get_linestyle() == "-"]
    assert [line.get_label() for line in solid] == list(PARAMETER_NAMES[2])
    assert [line.get_ydata()[-1] for line in solid] == pytest.approx([0.5, 0.6])
    dotted = [line for line in figure.axes[1].get_lines() if line.get_linestyle() == ":"]
    assert len(dotted) == 2


def test_the_outline_of_one_step_and_of_a_flight():
    assert step_outline([10.0], [1.0], 5.0, run_up=3.0) == ([7.0, 10.0, 10.0, 15.0],
                                                             [0.0, 0.0, 1.0, 1.0])
    xs, zs = step_outline([10.0, 20.0], [1.0, 3.0], 4.0, run_up=2.0)
    assert xs == [8.0, 10.0, 10.0, 20.0, 20.0, 24.0]  # each riser vertical, then its tread
    assert zs == [0.0, 0.0, 1.0, 1.0, 3.0, 3.0]
