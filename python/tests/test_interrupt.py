"""Ctrl-C stops a render as it stops `beatnote render`: after the GPU dispatch in
progress, with every resource freed, and the interpreter goes on (KeyboardInterrupt)."""

import select
import signal
import subprocess
import sys
import time

SCRIPT = r"""
import signal, sys, time
import beatnote

# Ctrl-C as at a terminal: a process started in the background by a shell without job
# control (CI scripts, `cmd &`) inherits SIGINT ignored, and Python then installs no
# handler of its own.
signal.signal(signal.SIGINT, signal.default_int_handler)

scene = beatnote.Scene.load(sys.argv[1])
quick = beatnote.render(scene)  # compiles the pipelines
# About 800 million paths: some 20 s on lavapipe with two cores, however warm.
scene.update({"camera.resolution": [256, 192], "camera.spp": 16384})
start = time.perf_counter()
try:
    # Inside the try: a signal that lands before the render starts is the same interrupt.
    print("rendering", flush=True)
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
        # Ctrl-C, repeated every half second until the render answers (as a user would
        # press it again; one that lands while the interpreter is between checks is
        # not lost then), and never once it has: the render after it must run.
        first = ""
        while not first:
            child.send_signal(signal.SIGINT)
            ready, _, _ = select.select([child.stdout], [], [], 0.5)
            if ready:
                first = child.stdout.readline() or "(the child ended) "
            assert time.perf_counter() - sent < 120, "the render never stopped"
        rest, err = child.communicate(timeout=120)
        out = first + rest
        stopped_after = time.perf_counter() - sent
    finally:
        child.kill()
    lines = out.split()
    assert child.returncode == 0, err
    assert lines[0] == "interrupted", out + err
    # Stopped within a few dispatches of the first signal (sent 1 s in), far short of
    # the whole render.
    assert float(lines[1]) < 8, out
    assert stopped_after < 30, (stopped_after, out)
    assert lines[-2:] == ["again", "True"], out
