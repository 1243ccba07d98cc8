"""The recording as Rerun's web viewer shows it: served by `rerun --web-viewer` on loopback ports and
rendered by headless Chromium (software WebGL through SwiftShader), its 3-D view and its plots draw.
Skipped where Chromium is not installed."""

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from suspension.cli import main

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
RERUN = str(Path(sys.executable).with_name("rerun"))
WIDTH, HEIGHT = 1600, 1000

pytestmark = pytest.mark.skipif(CHROMIUM is None or not Path(RERUN).exists(),
                                reason="needs Chromium (apt-get install chromium) and the rerun viewer")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Frame:
    """A loopback page that shows ``url`` full-window and holds one image request open for ``hold_s``
    of real time. Headless Chromium's virtual-time budget pauses while a request is pending, so the
    screenshot waits for the viewer's bundle, which compiles at its own (real-time) pace."""

    def __init__(self, url: str) -> None:
        import http.server
        import threading

        target = url

        class Handler(http.server.BaseHTTPRequestHandler):
            def do_GET(self):  # noqa: N802  (http.server's name)
                if self.path.startswith("/hold"):
                    time.sleep(float(self.path.split("=")[1]))
                    body, kind = b"GIF89a", "image/gif"
                else:
                    hold = self.path.split("=")[1] if "=" in self.path else "0"
                    body = (f"<!doctype html><body style='margin:0'><iframe src='{target}' "
                            f"style='border:0;width:100vw;height:100vh'></iframe>"
                            f"<img src='/hold?s={hold}' style='display:none'></body>").encode()
                    kind = "text/html"
                self.send_response(200)
                self.send_header("Content-Type", kind)
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *args):
                pass

        self.server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        threading.Thread(target=self.server.serve_forever, daemon=True).start()

    def url(self, hold_s: float) -> str:
        return f"http://127.0.0.1:{self.server.server_address[1]}/?hold={hold_s}"

    def close(self) -> None:
        self.server.shutdown()


def _spread(pixels: np.ndarray) -> float:
    """How much a region varies: 0 for a blank panel."""
    return float(np.std(pixels[..., :3]))


def test_web_viewer_draws_the_3d_scene_and_the_plots(tmp_path):
    rrd = tmp_path / "h.rrd"
    assert main(["compare", "half_car_iso8608_c_72kmh", "--duration", "2", "--skip-expect", "--rrd", str(rrd)]) == 0
    web, grpc = _free_port(), _free_port()
    # Its own process group: `rerun` is a launcher whose viewer server is a child process, and the
    # whole group must go when the test ends (a left-over server spins a core).
    server = subprocess.Popen([RERUN, "--web-viewer", "--web-viewer-port", str(web), "--port", str(grpc), str(rrd)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
                              env={"RERUN_ANALYTICS": "0", "PATH": "/usr/bin:/bin"})
    frame = _Frame(f"http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy")
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                socket.create_connection(("127.0.0.1", web), timeout=1).close()
                break
            except OSError:
                time.sleep(0.3)
        import matplotlib.image

        scene = plots = 0.0
        # The viewer's bundle compiles in real time, which a virtual-time budget alone does not wait
        # for: the page holds a request open for hold_s (see _Frame), longer at each attempt.
        for attempt, hold_s in enumerate((8.0, 20.0, 45.0)):
            shot = tmp_path / f"viewer{attempt}.png"
            subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-quic", "--no-first-run",
                            "--disable-background-networking", "--disable-component-update", "--disable-sync",
                            f"--user-data-dir={tmp_path / f'profile{attempt}'}", "--use-gl=angle",
                            "--use-angle=swiftshader", "--enable-unsafe-swiftshader", f"--window-size={WIDTH},{HEIGHT}",
                            "--virtual-time-budget=30000", f"--screenshot={shot}", frame.url(hold_s)],
                           capture_output=True, timeout=180)
            pixels = matplotlib.image.imread(shot)
            # The default blueprint: the 3-D view top left, the comfort plots in the middle column.
            scene = _spread(pixels[int(0.08 * HEIGHT):int(0.70 * HEIGHT), int(0.01 * WIDTH):int(0.32 * WIDTH)])
            plots = _spread(pixels[int(0.08 * HEIGHT):int(0.70 * HEIGHT), int(0.36 * WIDTH):int(0.65 * WIDTH)])
            if scene > 0.05 and plots > 0.05:
                break
        assert scene > 0.05, f"the 3-D view is blank (pixel spread {scene:.3f})"
        assert plots > 0.05, f"the plots are blank (pixel spread {plots:.3f})"
    finally:
        frame.close()
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=10)
