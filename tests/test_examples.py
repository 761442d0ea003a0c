import runpy
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_step_example_walks_and_reports():
    module = runpy.run_path(str(EXAMPLES / "walk_onto_a_step.py"))
    summary = module["main"](duration=2.0)
    assert summary["falls"] == 0
    assert summary["speed_bl_s"] > 1.0


README = Path(__file__).resolve().parents[1] / "README.md"


def readme_python_blocks() -> list[str]:
    """The README's ```python blocks, in order."""
    import re

    return re.findall(r"^```python\n(.*?)^```$", README.read_text(), flags=re.S | re.M)


def test_readme_python_snippets_run_as_written(capsys):
    blocks = readme_python_blocks()
    assert len(blocks) >= 3  # a study with evaluate, the closed loop, the Gymnasium env
    for number, block in enumerate(blocks):
        # Each in a namespace of its own: a block must bring its own imports and names.
        exec(compile(block, f"README.md python block {number}", "exec"), {"__name__": "readme"})
    printed = capsys.readouterr().out.splitlines()
    # The study: each coupling's walk, measured after its lock-in (about 3.3 BL/s).
    couplings = [line.split() for line in printed[:2]]
    assert [c for c, _ in couplings] == ["0.5", "1.0"]
    assert all(float(speed) > 2.0 for _, speed in couplings)
    walked = float(printed[2].split()[1])
    assert printed[2].endswith("mm in 2.0 s") and walked > 5  # about 3 BL/s for 2 s
    assert printed[3] == "1000"


def test_readme_states_the_venv_activation_before_bare_commands():
    text = README.read_text()
    first_bare = text.index("\nlocomotor ")
    assert ". .venv/bin/activate" in text[:first_bare]


def test_loop_overhead_benchmark_takes_a_short_duration():
    module = runpy.run_path(str(EXAMPLES.parent / "benchmarks" / "loop_overhead.py"))
    for duration in (1.0, 0.2):
        cpg, walknet, sns = module["configs"](duration)  # refuses nothing it will run
        assert cpg.duration == walknet.duration == duration and sns.duration == 10 * duration
