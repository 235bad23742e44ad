"""`stewart animate`: the figure's frames and geometry, leg colours, file size, no remote request,
errors, and (where Chromium exists) the frames playing in a headless browser."""

import json
import re
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

import stewart as st
from stewart.cli.animate import animate
from stewart.io import write_table
from stewart.viz.animate import (
    DIV_ID,
    FORCE_COLORSCALE,
    STROKE_COLORSCALE,
    animation_figure,
    animation_figure_dict,
    animation_html,
    animation_html_fragment,
)
from stewart.viz.run_folder import load_run_folder

AXES = ("X", "Y", "Z", "beta", "gamma", "delta")
LIMIT = 5e5
STROKE = (2.8, 3.6)  # the mathworks legs are 3.1538 m at home
Q0 = np.array([0.1, -0.05, 0.1, 0.05, -0.05, 0.1])

# A test app with the command under its own name, as `stewart` registers it.
_app = typer.Typer()
_app.callback()(lambda: None)
_app.command()(animate)
runner = CliRunner()


def _cli(*args):
    return runner.invoke(_app, ["animate", *map(str, args)])


def _scenario_text(duration: float, period: float, stroke: bool, controllers=("TCAC", "AC")) -> str:
    text = (f'name = "anim"\n[plant]\npreset = "mathworks"\n[task]\nq0 = {Q0.tolist()}\nqd = [0.0, 0.0, 0.0, 0.0, '
            f'0.0, 0.0]\nduration = {duration}\ncontrol_period = {period}\nforce_limit = {LIMIT}\n')
    if stroke:
        text += f"[actuator]\nstroke = {list(STROKE)}\n"
    for name in controllers:
        text += f'[[controller]]\nname = "{name}"\ntype = "pd"\nKP = 1e6\nKD = 1e5\n'
    return text


def _tau(t: np.ndarray, k: int) -> np.ndarray:
    """Known forces, shape (N, 6): leg 1 at +limit, 2 at -limit/2, 3 at 0, 4 at twice the limit (drawn
    as the limit), 5 at a quarter, 6 ramping from 0 to the limit over the run; the second run halved."""
    scale = 1.0 / (k + 1)
    fixed = np.array([1.0, -0.5, 0.0, 2.0, 0.25]) * LIMIT * scale
    return np.column_stack([np.broadcast_to(fixed, (len(t), 5)), LIMIT * scale * t / t[-1]])


def make_run(folder: Path, duration: float = 4.0, period: float = 0.01, stroke: bool = True, fmt: str = "csv",
             controllers=("TCAC", "AC")) -> Path:
    """A run folder as `stewart run` writes it (summary.json, one table per controller), with a
    pose that decays from Q0 to home and swings, so that every frame shows another pose."""
    folder.mkdir(parents=True)
    scenario = folder.parent / f"{folder.name}.toml"
    scenario.write_text(_scenario_text(duration, period, stroke, controllers))
    plat = st.presets.mathworks()
    t = np.arange(round(duration / period) + 1) * period
    runs = {}
    for k, name in enumerate(controllers):
        q = Q0 * np.exp(-t / (1.0 + k))[:, None] * np.cos(3 * t)[:, None]
        qd = np.column_stack([0.02 * np.sin(t), np.zeros((len(t), 5))])  # a moving reference, for the ghost
        table = {"t": t, **{f"e_{a}": q[:, i] - qd[:, i] for i, a in enumerate(AXES)}}
        table.update({f"tau_{i + 1}": v for i, v in enumerate(_tau(t, k).T)})
        table.update({f"q_{a}": q[:, i] for i, a in enumerate(AXES)})
        table.update({f"qd_{a}": qd[:, i] for i, a in enumerate(AXES)})
        L = np.array([st.leg_lengths(plat, qk) for qk in q])
        table.update({f"L_{i + 1}": L[:, i] for i in range(6)})
        write_table(table, folder / f"{name}.{fmt}", fmt)
        runs[name] = {"status": "completed", "type": "pd", "rows": len(t)}
    summary = {"scenario": "anim", "source": str(scenario), "duration": duration, "control_period": period,
               "force_limit": LIMIT, "runs": runs}
    (folder / "summary.json").write_text(json.dumps(summary))
    return folder


def _frame_traces(fig, frame) -> dict:
    """Trace name -> the frame's data for it."""
    return {fig.data[i].name: d for i, d in zip(frame.traces, frame.data)}


def _segments(trace) -> np.ndarray:
    """Leg endpoints of a lines trace with gaps, shape (6, 2, 3)."""
    xyz = np.array([[v for v in trace[d] if v is not None] for d in "xyz"], dtype=float).T
    return xyz.reshape(6, 2, 3)


def _expected_top(plat, q) -> np.ndarray:
    """Top joints p + R r_i, shape (6, 3), computed here from the rotation, not by the viz code."""
    p = np.asarray(q[:3]) + np.array([0.0, 0.0, plat.home_height])
    return p + plat.top_points @ st.rotation(q[3:]).T


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return make_run(tmp_path_factory.mktemp("anim") / "run")


@pytest.fixture(scope="module")
def folder(run_dir):
    return load_run_folder(run_dir)


@pytest.fixture(scope="module")
def figure(folder):
    return animation_figure(folder.platform, folder.runs, folder.force_limit, folder.stroke, fps=25.0,
                            duration=folder.duration)


@pytest.mark.slow
def test_frames_count_and_leg_endpoints_follow_the_table(folder, figure):
    assert len(figure.frames) == 4 * 25 + 1
    plat = folder.platform
    tcac = folder.runs[0]
    for k in (0, 1, 37, 50, 100):
        row = int(np.argmin(np.abs(tcac.t - k / 25)))
        q, qd = tcac.q[row], tcac.qd[row]
        data = _frame_traces(figure, figure.frames[k])
        legs = _segments(data["TCAC: legs (colour: |tau| / limit)"])
        np.testing.assert_allclose(legs[:, 0], plat.base_points, atol=1e-4)
        np.testing.assert_allclose(legs[:, 1], _expected_top(plat, q), atol=1e-4)
        np.testing.assert_allclose(legs[:, 1] - legs[:, 0], st.leg_vectors(plat, q), atol=1e-4)
        top = np.array([data["TCAC: top plate"][d] for d in "xyz"], dtype=float).T
        assert top.shape == (7, 3) and np.allclose(top[0], top[-1])  # a closed ring through the six joints
        np.testing.assert_allclose(np.sort(top[:6], axis=0), np.sort(_expected_top(plat, q), axis=0), atol=1e-4)
        ghost = np.array([[v for v in data["reference pose q_d (ghost)"][d] if v is not None] for d in "xyz"]).T
        np.testing.assert_allclose(np.sort(ghost[:6], axis=0), np.sort(_expected_top(plat, qd), axis=0), atol=1e-4)
    # the frames differ: the pose moves
    first = _segments(_frame_traces(figure, figure.frames[0])["AC: legs (colour: |tau| / limit)"])
    later = _segments(_frame_traces(figure, figure.frames[10])["AC: legs (colour: |tau| / limit)"])
    assert np.max(np.abs(first - later)) > 1e-2


def test_side_layout_has_a_scene_per_run_and_controls(figure):
    scenes = {tr.scene for tr in figure.data}
    assert scenes == {"scene", "scene2"}
    assert {tr.type for tr in figure.data} == {"scatter3d", "mesh3d"}  # no geo trace: nothing to fetch
    labels = [b.label for b in figure.layout.updatemenus[0].buttons]
    assert labels == ["Play", "Pause"]
    steps = figure.layout.sliders[0].steps
    assert len(steps) == len(figure.frames) and steps[25].label == "1.00"
    assert list(steps[25].args[0]) == [figure.frames[25].name]
    play = figure.layout.updatemenus[0].buttons[0].args[1]
    assert play["frame"]["duration"] == pytest.approx(40.0)  # 25 frames/s: one simulated second a second


def test_overlay_layout_shares_one_scene_and_one_ghost(folder):
    fig = animation_figure(folder.platform, folder.runs, folder.force_limit, None, fps=5.0, duration=1.0,
                           layout="overlay")
    assert {tr.scene for tr in fig.data} == {"scene"}
    names = [tr.name for tr in fig.data]
    assert names.count("reference pose q_d (ghost)") == 1
    assert "TCAC: top plate" in names and "AC: top plate" in names
    plates = {tr.name: tr.line.color for tr in fig.data if (tr.name or "").endswith("top plate")}
    # each controller in its colour of every figure (stewart._internal.styles): TCAC C3, AC C0 of matplotlib's cycle
    assert plates == {"TCAC: top plate": "rgb(214, 39, 40)", "AC: top plate": "rgb(31, 119, 180)"}
    assert not any("stroke" in (n or "") for n in names)  # no stroke given: no stroke markers
    assert len(fig.frames) == 6


def test_leg_colour_is_the_force_over_the_limit_on_a_fixed_scale(figure):
    legs = next(tr for tr in figure.data if tr.name == "TCAC: legs (colour: |tau| / limit)")
    assert legs.line.cmin == 0 and legs.line.cmax == 1 and legs.line.showscale
    assert [tuple(c) for c in legs.line.colorscale] == [tuple(c) for c in FORCE_COLORSCALE]
    for k, ramp in ((0, 0.0), (50, 0.5), (100, 1.0)):
        colour = _frame_traces(figure, figure.frames[k])["TCAC: legs (colour: |tau| / limit)"].line.color
        # legs 1..5 at |tau| / limit = 1, 0.5, 0, 2 (shown as 1), 0.25; leg 6 ramps; both ends and the gap alike
        assert list(colour) == [v for v in (1.0, 0.5, 0.0, 1.0, 0.25, ramp) for _ in range(3)]
    ac = _frame_traces(figure, figure.frames[100])["AC: legs (colour: |tau| / limit)"].line.color
    assert list(ac)[::3] == [0.5, 0.25, 0.0, 1.0, 0.125, 0.5]  # the second run's forces are halved
    ac_trace = next(tr for tr in figure.data if tr.name == "AC: legs (colour: |tau| / limit)")
    assert not ac_trace.line.showscale  # one colour bar for the figure


def test_stroke_markers_show_the_place_in_the_stroke(folder, figure):
    marks = next(tr for tr in figure.data if tr.name == "TCAC: stroke used")
    assert [tuple(c) for c in marks.marker.colorscale] == [tuple(c) for c in STROKE_COLORSCALE]
    run = folder.runs[0]
    row = int(np.argmin(np.abs(run.t - 2.0)))
    L = st.leg_lengths(folder.platform, run.q[row])
    got = _frame_traces(figure, figure.frames[50])["TCAC: stroke used"]
    np.testing.assert_allclose(got.marker.color, (L - STROKE[0]) / (STROKE[1] - STROKE[0]), atol=1e-3)
    mid = (folder.platform.base_points + _expected_top(folder.platform, run.q[row])) / 2
    np.testing.assert_allclose(np.array([got.x, got.y, got.z]).T, mid, atol=1e-4)


def test_the_figure_dict_is_the_checked_figure_and_writes_the_same_page(folder):
    """The report's path (the figure dict, frames never built as plotly objects) holds exactly what
    plotly's checked Figure holds, and both write the same traces, layout and frames."""
    args = (folder.platform, folder.runs, folder.force_limit, folder.stroke, 5.0, 1.0, "side", "anim")
    spec = animation_figure_dict(*args)
    checked = animation_figure(*args)
    assert len(spec["frames"]) == len(checked.frames) == 6
    assert checked.to_dict() == spec  # every property valid, and already in plotly's form

    pages = [sent_figure(animation_html_fragment(f, div_id="a")) for f in (spec, checked)]
    assert pages[0] == pages[1] and len(pages[0]["frames"]) == 6


def sent_figure(fragment: str) -> dict:
    """The ``<div>`` id, traces, layout and frames that a fragment hands to plotly.js, read from its
    ``Plotly.newPlot`` and ``Plotly.addFrames`` calls."""
    decode = json.JSONDecoder().raw_decode
    call = fragment[fragment.rindex("Plotly.newPlot("):]
    div_id, at = decode(call, call.index('"'))
    data, at = decode(call, call.index("[", at))
    layout, _ = decode(call, call.index("{", at))
    frames_call = call[call.index("Plotly.addFrames("):]
    frames, _ = decode(frames_call, frames_call.index("["))
    return {"id": div_id, "data": data, "layout": layout, "frames": frames}


def _no_remote_request(html: str) -> None:
    tags = re.findall(r"<(?:script|link|img|iframe|source)\b[^>]*>", html, flags=re.IGNORECASE)
    assert tags and all(not re.search(r"\b(?:src|href)\s*=", t, flags=re.IGNORECASE) for t in tags), tags
    assert not re.search(r"<(?:script|link)[^>]*(?:src|href)\s*=\s*[\"']?(?:https?:)?//", html, flags=re.IGNORECASE)
    assert "MathJax.js" not in html and "mathjax@" not in html.lower()
    # plotly.js fetches topojson for geo traces only; the figure's own JSON (after the bundle) has none
    call = html[html.rindex("Plotly.newPlot("):]
    data, _ = json.JSONDecoder().raw_decode(call[call.index("["):])
    types = {trace["type"] for trace in data}
    assert types == {"scatter3d", "mesh3d"}, types


@pytest.mark.slow
def test_cli_writes_one_small_self_contained_file(run_dir, tmp_path):
    out = tmp_path / "anim.html"
    res = _cli(run_dir, "--out", out)
    assert res.exit_code == 0, res.output
    size = out.stat().st_size
    assert size < 10e6, size  # two controllers, 4 s at 25 frames/s (acceptance: < 20 MB)
    html = out.read_text(encoding="utf-8")
    assert f'id="{DIV_ID}"' in html and "<title>stewart animate: anim</title>" in html
    _no_remote_request(html)
    assert list(tmp_path.iterdir()) == [out]  # no temporary file left beside it


def test_fragment_embeds_without_the_page(figure):
    frag = animation_html_fragment(figure, div_id="anim-1")
    assert frag.lstrip().startswith("<div") and 'id="anim-1"' in frag and "<html" not in frag
    assert len(frag) < 2e6  # plotly.js not inlined: the page loads it once
    with_js = animation_html_fragment(figure, include_plotlyjs=True)
    assert len(with_js) > len(frag) + 3e6
    _no_remote_request(with_js)


@pytest.mark.parametrize("fmt", ["parquet", "mat"])
def test_reads_every_table_format(tmp_path, fmt):
    run = make_run(tmp_path / "run", duration=0.2, fmt=fmt, controllers=("PD",))
    out = tmp_path / "a.html"
    res = _cli(run, "--out", out, "--fps", 10)
    assert res.exit_code == 0, res.output
    assert "3 frames" in res.output


def _refused(res, out: Path, *words):
    assert res.exit_code == 2, res.output
    text = res.output.strip()
    assert text.startswith("error:") and "\n" not in text and "Traceback" not in text, text
    for w in words:
        assert w in text, text
    assert not out.exists()


def test_errors_exit_2_and_write_nothing(run_dir, tmp_path):
    out = tmp_path / "a.html"
    _refused(_cli(tmp_path / "missing", "--out", out), out, "RUN_DIR", "nothing at that path")
    (tmp_path / "empty").mkdir()
    _refused(_cli(tmp_path / "empty", "--out", out), out, "no summary.json")
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "summary.json").write_text('{"runs": []}')
    _refused(_cli(bad, "--out", out), out, "summary.json lacks")
    _refused(_cli(run_dir, "--controller", "PID", "--out", out), out, "--controller", "PID", "TCAC")
    _refused(_cli(run_dir, "--layout", "grid", "--out", out), out, "--layout")
    _refused(_cli(run_dir, "--fps", 0, "--out", out), out, "--fps")
    _refused(_cli(run_dir, "--out", tmp_path / "a.png"), tmp_path / "a.png", ".html")
    _refused(_cli(run_dir, "--out", run_dir / "a.html"), run_dir / "a.html", "outside the run folder")
    _refused(_cli(run_dir, "--out", tmp_path / "no" / "a.html"), tmp_path / "no" / "a.html", "does not exist")


def test_video_options_are_checked_before_any_work(run_dir, tmp_path):
    video = tmp_path / "v.mp4"
    _refused(_cli(run_dir), video, "--out", "--video")  # neither output
    _refused(_cli(run_dir, "--video", tmp_path / "v.avi"), tmp_path / "v.avi", "--video", ".mp4")
    _refused(_cli(run_dir, "--video", video), video, "exactly one run")  # two runs in the folder
    _refused(_cli(run_dir, "--controller", "AC", "--video", run_dir / "v.mp4"), run_dir / "v.mp4",
             "outside the run folder")


@pytest.mark.slow
def test_video_of_one_run_or_a_plain_reason(tmp_path):
    """Where MuJoCo renders offscreen, an MP4 of the run; elsewhere exit 2 naming MUJOCO_GL."""
    run = make_run(tmp_path / "run", duration=0.4, controllers=("PD",))
    video, page = tmp_path / "v.mp4", tmp_path / "v.html"
    res = _cli(run, "--video", video, "--out", page, "--fps", 10)
    if res.exit_code == 0:
        assert "wrote" in res.output and "5 frames" in res.output, res.output
        assert video.read_bytes()[4:8] == b"ftyp" and page.exists()  # an MP4 container, and the page
    else:  # no offscreen renderer, or the optional extra `video` is not installed: said plainly
        import importlib.util
        missing = [m for m in ("imageio", "imageio_ffmpeg") if importlib.util.find_spec(m) is None]
        _refused(res, video, "stewart[video]" if missing else "MUJOCO_GL")
        assert not page.exists()


def test_never_replaces_a_file_without_force(run_dir, tmp_path):
    out = tmp_path / "mine.html"
    out.write_text("mine")
    res = _cli(run_dir, "--controller", "AC", "--fps", 2, "--out", out)
    assert res.exit_code == 2 and "--force" in res.output and out.read_text() == "mine"
    res = _cli(run_dir, "--controller", "AC", "--fps", 2, "--out", out, "--force")
    assert res.exit_code == 0, res.output
    assert out.read_text(encoding="utf-8").startswith("<!doctype html>")


def test_scenario_gone_or_changed_is_refused(tmp_path):
    run = make_run(tmp_path / "run", duration=0.2, controllers=("PD",))
    scenario = tmp_path / "run.toml"
    text = scenario.read_text()
    out = tmp_path / "a.html"
    scenario.unlink()
    _refused(_cli(run, "--out", out), out, "source", "gone", "--scenario")
    # another platform: the leg lengths at the run's poses differ from the table's L_*
    other = tmp_path / "other.toml"
    other.write_text(text.replace('preset = "mathworks"', 'preset = "liu-6-3"').replace("[actuator]\nstroke = "
                                                                                        "[2.8, 3.6]\n", ""))
    _refused(_cli(run, "--scenario", other, "--out", out), out, "L_*", "the platform the run moved")
    scenario.write_text(text)
    res = _cli(run, "--scenario", scenario, "--out", out)
    assert res.exit_code == 0, res.output


def test_a_real_run_animates(tmp_path):
    """End to end: `stewart run` of a short `paper` and its animation, frames on the table's rows."""
    from stewart.report.runner import RunOptions, run_scenario
    text = Path("scenarios/paper.toml").read_text().replace("duration = 4.0", "duration = 0.2")
    text = text.replace("start = 2.0", "start = 0.1").replace("stop = 2.01", "stop = 0.11")
    scenario = tmp_path / "short.toml"
    scenario.write_text(text)
    run = tmp_path / "run"
    run_scenario(scenario, run, RunOptions(fmt="parquet"))
    folder = load_run_folder(run)
    assert [r.controller for r in folder.runs] == ["TCAC", "AC"]
    fig = animation_figure(folder.platform, folder.runs, folder.force_limit, folder.stroke, duration=folder.duration)
    assert len(fig.frames) == 6
    import pyarrow.parquet as pq
    tab = pq.read_table(run / "AC.parquet").to_pydict()
    row = int(np.argmin(np.abs(np.array(tab["t"]) - 0.12)))
    q = np.array([tab[f"q_{a}"][row] for a in AXES])
    legs = _segments(_frame_traces(fig, fig.frames[3])["AC: legs (colour: |tau| / limit)"])
    np.testing.assert_allclose(legs[:, 1], _expected_top(folder.platform, q), atol=1e-4)
    colour = _frame_traces(fig, fig.frames[3])["AC: legs (colour: |tau| / limit)"].line.color
    tau = np.array([tab[f"tau_{i}"][row] for i in range(1, 7)])
    np.testing.assert_allclose(list(colour)[::3], np.abs(tau) / 5e5, atol=1e-3)


# -- headless Chromium: the frames play and nothing errs ------------------------------------------

# Run before plotly, in a copy of the page: record errors (window.onerror and console.error), then
# play every frame with Plotly.animate and write the outcome into the title, which --dump-dom shows.
# requestAnimationFrame becomes a 16 ms timer, so that the frames advance in Chromium's virtual time
# (its --virtual-time-budget otherwise runs out while plotly waits for real animation frames).
_PROBE = """<script>
window.__errors = [];
window.addEventListener('error', function (e) { window.__errors.push('onerror: ' + e.message); });
(function () {
  var original = console.error;
  console.error = function () { window.__errors.push('console.error: ' + Array.prototype.join.call(arguments, ' '));
                                return original.apply(console, arguments); };
})();
window.requestAnimationFrame = function (cb) { return setTimeout(function () { cb(performance.now()); }, 16); };
window.cancelAnimationFrame = function (id) { clearTimeout(id); };
window.addEventListener('load', function () {
  var gd = document.getElementById('%(div)s');
  var seen = 0;
  gd.on('plotly_animatingframe', function () { seen += 1; });
  Plotly.animate(gd, null, {frame: {duration: 0, redraw: true}, transition: {duration: 0}, mode: 'immediate'})
    .then(function () {
      var last = gd._transitionData._frames[gd._transitionData._frames.length - 1];
      var idx = last.traces[0];
      var same = JSON.stringify(gd.data[idx].x) === JSON.stringify(last.data[0].x);
      document.title = 'result:' + JSON.stringify({frames: seen, errors: window.__errors,
        slider: gd._fullLayout.sliders[0].active, lastFrameShown: same,
        colorbars: document.querySelectorAll('.colorbar').length, gl: document.querySelectorAll('canvas').length});
    }, function (err) { document.title = 'result:' + JSON.stringify({failed: String(err), errors: window.__errors}); });
});
</script>"""
_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
          "--disable-background-networking", "--disable-component-update", "--disable-sync", "--hide-scrollbars",
          "--virtual-time-budget=20000"]


@pytest.mark.slow
@pytest.mark.subprocess
def test_frames_play_in_headless_chromium(tmp_path):
    from stewart.reproduce.html_check import find_chromium
    exe = find_chromium()
    if exe is None:
        pytest.skip("Chromium is not installed")
    run = make_run(tmp_path / "run", duration=0.4, period=0.01)
    folder = load_run_folder(run)
    fig = animation_figure(folder.platform, folder.runs, folder.force_limit, folder.stroke, fps=25.0,
                           duration=folder.duration, title="anim")
    page = animation_html(fig).replace("<head>", "<head>" + _PROBE % {"div": DIV_ID}, 1)
    probe = tmp_path / "probe.html"
    probe.write_text(page, encoding="utf-8")
    with tempfile.TemporaryDirectory() as profile:
        dom = subprocess.run([exe, *_FLAGS, f"--user-data-dir={profile}", "--dump-dom", probe.as_uri()],
                             capture_output=True, text=True, timeout=240, check=False)
    assert dom.returncode == 0, dom.stderr[-2000:]
    title = re.search(r"<title>result:(.*?)</title>", dom.stdout, flags=re.DOTALL)
    assert title, dom.stdout[:500]
    import html as html_lib
    result = json.loads(html_lib.unescape(title.group(1)))
    assert result["errors"] == [], result
    assert result["frames"] == len(fig.frames) == 11, result
    assert result["slider"] == 10 and result["lastFrameShown"], result
    assert result["colorbars"] == 2, result  # force and stroke scales survive the frames
