"""Look at a recording as a person would, without a display: serve it with ``rerun --serve-web`` on
127.0.0.1 and photograph the web viewer in headless Chromium (Debian's ``chromium``), driven by
Playwright with that system browser. Software rendering: ``renderer=webgl`` in the viewer URL and
SwiftShader; the default WebGPU path crashes without a GPU.

Needs the ``[screenshot]`` extra (playwright) and ``apt-get install chromium``.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..config.schema import ConfigError
from .files import write_bytes_atomic

CHROMIUM = ("/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome")
FLAGS = ["--headless=new", "--no-sandbox", "--disable-gpu", "--use-gl=angle", "--use-angle=swiftshader",
         "--enable-unsafe-swiftshader", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync"]  # fmt: skip


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_port(port: int, seconds: float) -> None:
    deadline = time.time() + seconds
    while time.time() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise ConfigError(f"rerun: the web viewer did not start on port {port}")


def screenshot(rrd: Path, png: Path, width: int = 1800, height: int = 1000, settle_s: float = 20.0) -> Path:
    """Serve ``rrd`` and save a PNG of the viewer as it opens (its default blueprint and timeline)."""
    rrd = Path(rrd)
    if not rrd.is_file():  # the user's own mistake first, then what the machine lacks
        raise ConfigError(f"{rrd}: cannot read: no such recording")
    try:
        from playwright.sync_api import sync_playwright  # imported here: the [screenshot] extra
    except ImportError:
        raise ConfigError("screenshot: needs playwright (pip install 'anytime-learning[screenshot]')") from None
    browser = next((b for b in CHROMIUM if Path(b).exists()), None)
    if browser is None:
        raise ConfigError("screenshot: no Chromium found; install Debian's: apt-get install chromium")
    exe = shutil.which("rerun") or os.path.join(os.path.dirname(sys.executable), "rerun")
    web, grpc = _free_port(), _free_port()
    home = tempfile.mkdtemp(prefix="rerun-home-")  # the viewer writes analytics under HOME
    server = subprocess.Popen([exe, "--serve-web", str(rrd), "--bind", "127.0.0.1", "--web-viewer-port", str(web),
                               "--port", str(grpc)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              env={**os.environ, "HOME": home}, start_new_session=True)  # fmt: skip
    try:
        _wait_port(web, 30)
        _wait_port(grpc, 30)
        url = f"http://127.0.0.1:{web}/?url=rerun%2Bhttp://127.0.0.1:{grpc}/proxy&renderer=webgl"
        with sync_playwright() as p:
            b = p.chromium.launch(executable_path=browser, args=FLAGS, headless=True)
            page = b.new_page(viewport={"width": width, "height": height})
            page.goto(url, wait_until="load", timeout=60_000)
            page.wait_for_timeout(settle_s * 1000)
            data = page.screenshot(type="png", timeout=180_000)
            b.close()
        write_bytes_atomic(Path(png), data)
        return Path(png)
    finally:  # the whole group: `rerun` may be a wrapper (a pyenv shim, the Python entry point) around the viewer
        _stop(server)
        shutil.rmtree(home, ignore_errors=True)


def _stop(server: subprocess.Popen) -> None:
    """Terminate the server's whole process group, then kill what is left of it."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(server.pid, sig)
        except ProcessLookupError:
            break
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pass
        time.sleep(0.5)
