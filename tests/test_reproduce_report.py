"""``locomotor reproduce`` end to end on a small table of the tests' own (one real run of the
hopper replay, with its video): the verdicts, --strict, reuse, the pages in a real browser."""

import json
import os
import shutil
from pathlib import Path

import pytest

from locomotor.cli import main
from locomotor.reproduce.claims import load_file
from locomotor.reproduce.runs import reusable

DEMO = Path(__file__).parent / "data" / "claims_demo.toml"
ARTIFACTS = Path(__file__).parent.parent / "test-artifacts"


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """The demo table reproduced once with --strict: (folder, exit status, results)."""
    out = tmp_path_factory.mktemp("report") / "reports"
    status = main(["reproduce", str(DEMO), "--out", str(out), "--strict", "--no-progress"])
    return out, status, json.loads((out / "results.json").read_text())


def test_an_impossible_tolerance_deviates_and_strict_exits_non_zero(report):
    out, status, results = report
    verdicts = {row["id"]: row["verdict"] for row in results["papers"][0]["rows"]}
    assert verdicts == {"steps": "agrees", "impossible": "deviates", "same": "agrees",
                        "later": "not built"}
    assert status == 1
    page = (out / "demo.html").read_text()
    assert page.count('class="deviates"') == 1 and "within ±0 of 1000" in page


def test_a_run_is_reused_only_with_the_same_config_and_code(report, tmp_path, capsys):
    out, _, results = report
    run = results["papers"][0]["runs"]["replay"]
    assert run["outcome"] == "made"
    copy = tmp_path / "reports"
    shutil.copytree(out, copy)
    assert main(["reproduce", str(DEMO), "--out", str(copy), "--no-progress"]) == 0
    again = json.loads((copy / "results.json").read_text())
    assert again["papers"][0]["runs"]["replay"]["outcome"] == "reused"
    spec = load_file(DEMO).runs["replay"]
    folder = copy / run["folder"]
    assert reusable(folder, spec, quick=False)
    config = json.loads((folder / "config.json").read_text())
    config["config"]["goal_steps"] = 11  # a run of another config
    (folder / "config.json").write_text(json.dumps(config))
    assert not reusable(folder, spec, quick=False)
    provenance = json.loads((out / run["folder"] / "provenance.json").read_text())
    assert provenance["code"]["hash"] and provenance["machine"]["cores"] >= 1
    assert provenance["command"].startswith("locomotor run hopper-replay-v1 --out ")
    (folder / "config.json").write_text((out / run["folder"] / "config.json").read_text())
    provenance["code"]["hash"] = "0" * 64  # a run of other code
    (folder / "provenance.json").write_text(json.dumps(provenance))
    assert not reusable(folder, spec, quick=False)


def _chromium() -> str | None:
    for name in (os.environ.get("LOCOMOTOR_CHROMIUM", ""), "chromium", "chromium-browser"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


_VIDEO_STATE = """async () => {
    const video = document.querySelector('video');
    if (!video) return null;
    if (video.readyState < 1 && !video.error) {
        await new Promise(done => {
            video.addEventListener('loadedmetadata', done);
            video.addEventListener('error', done);
            setTimeout(done, 10000);
        });
    }
    const source = video.querySelector('source');
    return {ready: video.readyState, error: video.error && video.error.code,
            duration: video.duration, canPlay: video.canPlayType(source.type)};
}"""


@pytest.mark.skipif(_chromium() is None, reason="no Chromium here: .ci/run installs Debian's "
                    "chromium package; elsewhere install it (apt-get install chromium) or set "
                    "LOCOMOTOR_CHROMIUM to a Chromium executable")
def test_the_pages_in_a_real_browser(report):
    from playwright.sync_api import sync_playwright

    out, _, results = report
    rows = results["papers"][0]["rows"]
    run_folder = out / results["papers"][0]["runs"]["replay"]["folder"]
    ARTIFACTS.mkdir(exist_ok=True)
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=_chromium(),
                                             args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        problems = []
        page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda error: problems.append(str(error)))
        page.on("requestfailed", lambda request: problems.append(f"failed: {request.url}"))
        for path, expected_rows, has_video in ((out / "index.html", 1, False),
                                               (out / "demo.html", len(rows), True),
                                               (run_folder / "report.html", len(rows) - 1,
                                                True)):
            page.goto(path.as_uri())
            page.wait_for_load_state("load")
            table = "table.rows" if path.name != "index.html" else "table.papers"
            assert page.locator(f"{table} tbody tr").count() == expected_rows, path
            if path.name == "demo.html":
                shown = page.locator("table.rows tbody tr td:first-child").all_inner_texts()
                assert [text.split("\n")[0] for text in shown] == [r["what"] for r in rows]
            widths = page.evaluate("[...document.images].map(image => image.naturalWidth)")
            assert all(width > 0 for width in widths), (path, widths)
            assert bool(widths) == has_video  # the run's plot is on both run pages
            video = page.evaluate(_VIDEO_STATE)
            if has_video:
                assert video["error"] is None and video["ready"] >= 1, video
                assert video["canPlay"] in ("maybe", "probably") and video["duration"] > 0
            else:
                assert video is None
            page.screenshot(path=str(ARTIFACTS / f"report-{path.parent.name}-{path.stem}.png"),
                            full_page=True)
        browser.close()
    assert problems == []
