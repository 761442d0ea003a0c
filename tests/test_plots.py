"""Plot functions write real PNGs and draw what they are given."""

import numpy as np
import pytest
from matplotlib.figure import Figure

from locomotor.analysis.plots import (
    plot_attitude,
    plot_com_path,
    plot_joint_traces,
    plot_load_and_strain,
    plot_stepping_diagram,
)

DT = 0.001
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def assert_png(path):
    data = path.read_bytes()
    assert len(data) > 1000
    assert data.startswith(PNG_MAGIC)


def tripod(n_samples=1000, period=100):
    t = np.arange(n_samples)[:, None]
    offsets = np.array([0, 50, 0, 50, 0, 50])
    return ((t - offsets) % period) < period // 2


def test_stepping_diagram_draws_one_bar_set_per_leg(tmp_path):
    contacts = tripod(1020)
    contacts[:, 5] = True  # R3 never swings: still gets its (empty) bar set
    path = tmp_path / "steps.png"
    figure = plot_stepping_diagram(contacts, DT, ("L1", "L2", "L3", "R1", "R2", "R3"), path=path)
    assert_png(path)
    (axes,) = figure.axes
    assert len(axes.collections) == 6
    # Legs in phase 0 swing in [50, 100), ... [950, 1000): 10 bars. Legs in phase 0.5 swing
    # in [0, 50), ... [900, 950) and once more, cut off, in [1000, 1020): 11 bars.
    bars = [len(collection.get_paths()) for collection in axes.collections]
    assert bars == [10, 11, 10, 11, 10, 0]
    assert [label.get_text() for label in axes.get_yticklabels()] == [
        "R3",
        "R2",
        "R1",
        "L3",
        "L2",
        "L1",
    ]


def test_stepping_diagram_bar_times_in_seconds():
    contact = np.ones((100, 1), dtype=bool)
    contact[20:30] = False
    figure = plot_stepping_diagram(contact, 0.01, leg_names=["only"])
    (bar,) = figure.axes[0].collections[0].get_paths()
    xs = bar.vertices[:, 0]
    assert xs.min() == pytest.approx(0.2)
    assert xs.max() == pytest.approx(0.3)


def test_stepping_diagrams_side_by_side_for_quadruped(tmp_path):
    figure = Figure()
    left, right = figure.subplots(1, 2)
    names = ["LF", "LH", "RF", "RH"]
    trot = tripod()[:, [0, 1, 3, 2]]
    plot_stepping_diagram(trot, DT, names, ax=left, title="trot")
    returned = plot_stepping_diagram(trot[:, [0, 2, 1, 3]], DT, names, ax=right)
    assert returned is figure
    assert len(left.collections) == 4
    assert len(right.collections) == 4
    returned.savefig(tmp_path / "pair.png")
    assert_png(tmp_path / "pair.png")


def test_stepping_diagram_rejects_wrong_leg_names():
    with pytest.raises(ValueError, match="leg_names"):
        plot_stepping_diagram(tripod(), DT, ["L1", "L2"])


def test_joint_traces_with_reference(tmp_path):
    times = np.arange(500) * DT
    angles = np.column_stack([np.sin(2 * np.pi * 5 * times + k) for k in range(18)]) * 0.5
    names = [f"{leg}_{joint}" for leg in ("L1", "L2", "L3", "R1", "R2", "R3") for joint in "cft"]
    path = tmp_path / "joints.png"
    figure = plot_joint_traces(times, angles, names, reference=angles * 0.9, path=path)
    assert_png(path)
    visible = [axes for axes in figure.axes if axes.get_visible()]
    assert len(visible) == 18
    measured, reference = visible[0].get_lines()
    assert np.max(measured.get_ydata()) == pytest.approx(np.degrees(np.max(angles[:, 0])))
    assert reference.get_linestyle() == "--"


def test_joint_traces_reject_mismatched_names():
    with pytest.raises(ValueError, match="joint_names"):
        plot_joint_traces(np.arange(10.0), np.zeros((10, 3)), ["a", "b"])
    with pytest.raises(ValueError, match="reference"):
        plot_joint_traces(np.arange(10.0), np.zeros((10, 2)), ["a", "b"], np.zeros((10, 3)))


@pytest.mark.parametrize(("scale", "unit"), [(0.05, "mm"), (5.0, "m")])
def test_com_path_chooses_units(tmp_path, scale, unit):
    s = np.linspace(0, 1, 200)
    com = np.column_stack((scale * s, 0.1 * scale * np.sin(6 * s), np.full_like(s, 0.03)))
    path = tmp_path / f"path_{unit}.png"
    figure = plot_com_path(com, path=path)
    assert_png(path)
    axes = figure.axes[0]
    assert axes.get_xlabel() == f"x ({unit})"
    factor = 1000.0 if unit == "mm" else 1.0
    assert np.max(axes.get_lines()[0].get_xdata()) == pytest.approx(scale * factor)


def test_attitude_plots_degrees(tmp_path):
    times = np.arange(300) * DT
    rpy = np.column_stack((0.1 * np.sin(times * 20), np.full_like(times, 0.05), times))
    path = tmp_path / "attitude.png"
    figure = plot_attitude(times, rpy, path=path)
    assert_png(path)
    assert len(figure.axes) == 3
    pitch_line = figure.axes[1].get_lines()[0]
    np.testing.assert_allclose(pitch_line.get_ydata(), np.degrees(0.05))
    with pytest.raises(ValueError, match="rpy"):
        plot_attitude(times, rpy[:, :2])


def test_stepping_diagram_shows_the_runs_own_times_and_says_black_is_swing():
    # The last second of a 10 s run: samples from 9.0 s on.
    contact = np.ones((100, 1), dtype=bool)
    contact[20:30] = False
    figure = plot_stepping_diagram(contact, 0.01, leg_names=["only"], t0=9.0)
    (axes,) = figure.axes
    assert axes.get_xlim() == pytest.approx((9.0, 10.0))
    (bar,) = axes.collections[0].get_paths()
    assert bar.vertices[:, 0].min() == pytest.approx(9.2)
    assert bar.vertices[:, 0].max() == pytest.approx(9.3)
    key = {text.get_text(): patch.get_facecolor()
           for text, patch in zip(axes.get_legend().get_texts(),
                                  axes.get_legend().legend_handles, strict=True)}
    assert key == {"swing": (0.0, 0.0, 0.0, 1.0), "stance": (1.0, 1.0, 1.0, 1.0)}


def test_cpg_walker_stepping_diagram_reads_the_last_cycles_times(tmp_path, monkeypatch):
    from types import SimpleNamespace

    from locomotor.analysis import plots
    from locomotor.experiments import hexapod_cpg
    from locomotor.sim.recorder import Recording

    # A recorded 2 s fly tripod (period 0.1 s, record_dt 2 ms, samples at 0, 2 ms, ... 2 s):
    # the last 10 cycles are the last 500 samples, from 1.002 s, each drawn for 2 ms.
    n = 1001
    contacts = tripod(n, period=50)
    rec = Recording(time=np.arange(n) * 2e-3, joint_pos=np.zeros((n, 18)),
                    joint_vel=np.zeros((n, 18)), joint_cmd=np.zeros((n, 18)),
                    foot_force=np.zeros((n, 6)), foot_contact=contacts,
                    foot_clearance=np.zeros((n, 6)), body_pos=np.zeros((n, 3)),
                    body_quat=np.tile([1.0, 0, 0, 0], (n, 1)), signals=np.zeros((n, 0)),
                    joint_names=tuple(f"j{i}" for i in range(18)),
                    leg_names=tuple(f"leg{i}" for i in range(6)), signal_names=())
    drawn = []
    original = plots.plot_stepping_diagram
    monkeypatch.setattr(plots, "plot_stepping_diagram",
                        lambda *a, **k: drawn.append(original(*a, **k)) or drawn[-1])
    config = hexapod_cpg.HexapodCpgConfig(duration=2.0).resolved()
    hexapod_cpg.write_plots(SimpleNamespace(resolved=config), SimpleNamespace(recording=rec),
                            tmp_path)
    (figure,) = drawn
    assert figure.axes[0].get_xlim() == pytest.approx((1.002, 2.002))


def test_load_and_strain_has_every_trace_in_the_legend_and_both_axes_labelled(tmp_path):
    t = np.linspace(0.0, 2.0, 101)
    load = np.sin(t)[:, None] * np.ones(6)
    strain = 5 * np.cos(t)[:, None] * np.ones(6)
    names = ["L1", "L2", "L3", "R1", "R2", "R3"]
    path = tmp_path / "load_and_strain.png"
    figure = plot_load_and_strain(t, load, strain, names, path=path)
    assert_png(path)
    assert len(figure.axes) == 12  # a panel and its right-hand twin per leg
    keys = [text.get_text() for ax in figure.axes if ax.get_legend() is not None
            for text in ax.get_legend().get_texts()]
    assert sorted(keys) == ["load u (N m)", "strain y (mV)"]
    for ax in figure.axes:
        assert ax.get_ylabel()  # no unlabelled axis, left or right
        for line in ax.get_lines():
            assert line.get_label() in keys
    with pytest.raises(ValueError, match="strain has shape"):
        plot_load_and_strain(t, load, strain[:, :5], names)
