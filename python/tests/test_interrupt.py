"""Ctrl-C stops a render as it stops `beatnote render`: after the GPU dispatch in
progress, with every resource freed, and the interpreter goes on (KeyboardInterrupt)."""

import signal
import subprocess
import sys
import time

SCRIPT = r"""
import sys, time
import beatnote

scene = beatnote.Scene.load(sys.argv[1])
quick = beatnote.render(scene)  # compiles the pipelines
# About 200 million paths: some 20 s on lavapipe with two cores.
scene.update({"camera.resolution": [256, 192], "camera.spp": 4096})
print("rendering", flush=True)
start = time.perf_counter()
try:
    beatnote.render(scene)
    print("finished", time.perf_counter() - start, flush=True)
except KeyboardInterrupt:
    print("interrupted", time.perf_counter() - start, flush=True)
again = beatnote.render(sys.argv[1])
print("again", again.Z.tobytes() == quick.Z.tobytes(), flush=True)
"""


def test_ctrl_c_stops_a_render_and_the_module_goes_on(scene_path, tmp_path):
    script = tmp_path / "long_render.py"
    script.write_text(SCRIPT)
    child = subprocess.Popen(
        [sys.executable, str(script), str(scene_path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert child.stdout.readline().strip() == "rendering"
        time.sleep(1.0)
        sent = time.perf_counter()
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=120)
        stopped_after = time.perf_counter() - sent
    finally:
        child.kill()
    lines = out.split()
    assert child.returncode == 0, err
    assert lines[0] == "interrupted", out + err
    # Stopped within a few dispatches of the signal (sent 1 s in), far short of the
    # whole render.
    assert float(lines[1]) < 6, out
    assert stopped_after < 30, (stopped_after, out)
    assert lines[-2:] == ["again", "True"], out
