"""Open a page in headless Chromium (Debian package ``chromium``) over the DevTools
protocol on a pipe: console errors, uncaught exceptions, network requests, DOM
queries and a screenshot. Used by the report tests; needs no Python package."""

from __future__ import annotations

import atexit
import base64
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest

CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--hide-scrollbars",
                  "--mute-audio", "--remote-debugging-pipe")


PLOTS_DRAWN = ("(() => { const all = [...document.querySelectorAll('.plotly-graph-div')]; "
               "return document.readyState === 'complete' && all.length > 0 && "
               "all.every(d => d._fullLayout && "
               "d.querySelector('.main-svg')); })()")
"""JavaScript: every plotly figure on the page has been drawn."""

SETTLED = ("new Promise(done => requestAnimationFrame(() => requestAnimationFrame("
           "() => setTimeout(() => done(true), 100))))")
"""JavaScript: a promise kept once two frames have been drawn and the tasks queued by
then have run (a page's late drawing and errors come before it)."""


def chromium_or_skip() -> str:
    """The Chromium executable; under CI=true its absence fails the test, elsewhere skips."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    reason = "no Chromium on this machine (Debian package 'chromium'; .ci/run installs it)"
    if os.environ.get("CI") == "true":
        pytest.fail(f"CI=true but {reason}")
    pytest.skip(reason)


@dataclass
class PageVisit:
    """What happened while a page was open."""

    console_errors: list[str] = field(default_factory=list)
    exceptions: list[str] = field(default_factory=list)
    log_errors: list[str] = field(default_factory=list)
    requests: list[str] = field(default_factory=list)
    results: dict = field(default_factory=dict)
    screenshot: bytes = b""

    @property
    def problems(self) -> list[str]:
        """Console errors, exceptions, error log entries and any request off the file."""
        remote = [u for u in self.requests
                  if not u.startswith(("file:", "data:", "about:", "blob:"))]
        return (self.console_errors + self.exceptions + self.log_errors
                + [f"network request {u}" for u in remote])


class _Pipe:
    def __init__(self, executable: str, profile: str):
        to_chrome_r, self._to_chrome = os.pipe()
        self._from_chrome, from_chrome_w = os.pipe()

        def _fds():  # the DevTools pipe is the child's fd 3 (commands) and 4 (replies)
            import fcntl

            high_r = fcntl.fcntl(to_chrome_r, fcntl.F_DUPFD, 10)
            high_w = fcntl.fcntl(from_chrome_w, fcntl.F_DUPFD, 10)
            os.dup2(high_r, 3)  # dup2 to a new number: inheritable across exec
            os.dup2(high_w, 4)

        self.process = subprocess.Popen(
            [executable, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
            preexec_fn=_fds, close_fds=False)
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._buffer = b""
        self._id = 0
        self.events: list[dict] = []

    def send(self, method: str, params: dict | None = None, session: str | None = None,
             timeout: float = 60.0) -> dict:
        self._id += 1
        message = {"id": self._id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self._to_chrome, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            reply = self._next(deadline)
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def pump(self, seconds: float) -> None:
        """Collect events for ``seconds``."""
        deadline = time.monotonic() + seconds
        try:
            while True:
                self.events.append(self._next(deadline))
        except TimeoutError:
            pass

    def _next(self, deadline: float) -> dict:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no message from Chromium")
            ready, _, _ = select.select([self._from_chrome], [], [], left)
            if not ready:
                continue
            chunk = os.read(self._from_chrome, 1 << 20)
            if not chunk:
                err = self.process.stderr.read().decode(errors="replace")[-2000:] \
                    if self.process.poll() is not None else ""
                raise RuntimeError(f"Chromium closed the DevTools pipe: {err}")
            self._buffer += chunk
        message, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(message)

    def close(self) -> None:
        try:
            self.send("Browser.close", timeout=10)
        except (RuntimeError, TimeoutError, OSError):
            pass
        try:
            self.process.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        os.close(self._to_chrome)
        os.close(self._from_chrome)
        self.process.stderr.close()


_BROWSER: dict[str, object] = {}
"""This process's Chromium (``pipe``) and its profile folder: one browser for all
visits, a new page (target) for each."""


def _browser() -> _Pipe:
    """This process's Chromium, started on first use (and again if it has exited)."""
    pipe = _BROWSER.get("pipe")
    if pipe is not None and pipe.process.poll() is None:
        return pipe
    _close_browser()
    executable = chromium_or_skip()
    profile = tempfile.mkdtemp(prefix="imekf-chromium-")
    try:
        pipe = _Pipe(executable, profile)
    except OSError as exc:
        shutil.rmtree(profile, ignore_errors=True)
        pytest.fail(f"Chromium ({executable}) cannot start: {exc}")
    _BROWSER.update(pipe=pipe, profile=profile)
    return pipe


@atexit.register
def _close_browser() -> None:
    """Close this process's Chromium and remove its profile."""
    pipe, profile = _BROWSER.pop("pipe", None), _BROWSER.pop("profile", None)
    if pipe is not None:
        pipe.close()
    if profile is not None:
        shutil.rmtree(profile, ignore_errors=True)


def _settle(pipe: _Pipe, session: str) -> None:
    """Wait until the page has drawn what it was drawing (:data:`SETTLED`); the events
    sent before (console errors among them) are then in ``pipe.events``."""
    pipe.send("Runtime.evaluate", {"expression": SETTLED, "awaitPromise": True,
                                   "returnByValue": True}, session=session)


def visit(page: Path, queries: dict[str, str], width: int = 1400, height: int = 2400,
          ready: str = PLOTS_DRAWN,
          timeout: float = 120.0, url_query: str = "") -> PageVisit:
    """Open ``page`` from its file, wait until ``ready`` holds and the page is quiet,
    evaluate each JavaScript expression of ``queries`` in order (a value
    ``("click", expression)`` clicks the mouse at the ``[x, y]`` it returns, as a
    user would) and take a screenshot. ``url_query`` is appended to the page's address
    (``"?q=kalman"``)."""
    pipe = _browser()
    visit = PageVisit()
    session = None
    try:
        target = pipe.send("Target.createTarget", {"url": "about:blank"}, timeout=60)
    except (RuntimeError, TimeoutError, OSError) as exc:
        _close_browser()
        pytest.fail(f"Chromium did not open a page: {exc}")
    try:
        session = pipe.send("Target.attachToTarget", {"targetId": target["targetId"],
                                                      "flatten": True})["sessionId"]
        for domain in ("Runtime", "Log", "Network", "Page"):
            pipe.send(f"{domain}.enable", session=session)
        pipe.send("Emulation.setDeviceMetricsOverride",
                  {"width": width, "height": height, "deviceScaleFactor": 1,
                   "mobile": False}, session=session)
        pipe.send("Page.navigate", {"url": page.resolve().as_uri() + url_query},
                  session=session)
        deadline = time.monotonic() + timeout
        while True:
            done = pipe.send("Runtime.evaluate", {"expression": f"!!({ready})",
                                                  "returnByValue": True},
                             session=session)["result"].get("value")
            if done:
                break
            if time.monotonic() > deadline:
                pytest.fail(f"{page}: not ready after {timeout} s ({ready})")
            pipe.pump(0.05)
        _settle(pipe, session)  # plotly's last drawing and any late error
        for name, expression in queries.items():
            click = isinstance(expression, tuple)
            if click:  # ("click", expression giving the [x, y] to click, CSS px)
                expression = expression[1]
            reply = pipe.send("Runtime.evaluate", {"expression": expression,
                                                   "returnByValue": True,
                                                   "awaitPromise": True},
                              session=session)
            if "exceptionDetails" in reply:
                raise AssertionError(f"query {name}: {reply['exceptionDetails']}")
            visit.results[name] = reply["result"].get("value")
            if click:
                x, y = visit.results[name]
                for kind in ("mouseMoved", "mousePressed", "mouseReleased"):
                    pipe.send("Input.dispatchMouseEvent",
                              {"type": kind, "x": x, "y": y, "button": "left",
                               "clickCount": 0 if kind == "mouseMoved" else 1},
                              session=session)
                _settle(pipe, session)
        shot = pipe.send("Page.captureScreenshot", {"format": "png"}, session=session)
        visit.screenshot = base64.b64decode(shot["data"])
    finally:
        try:
            pipe.send("Target.closeTarget", {"targetId": target["targetId"]}, timeout=30)
        except (RuntimeError, TimeoutError, OSError):
            _close_browser()
    events = [e for e in pipe.events if session and e.get("sessionId") == session]
    pipe.events = []  # the next visit sees only its own page's events
    for event in events:
        method, params = event.get("method"), event.get("params", {})
        if method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
            visit.console_errors.append("console.error: " + " ".join(
                str(a.get("value", a.get("description", ""))) for a in params.get("args", [])))
        elif method == "Runtime.exceptionThrown":
            details = params.get("exceptionDetails", {})
            visit.exceptions.append("exception: " + str(
                details.get("exception", {}).get("description", details.get("text"))))
        elif method == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
            visit.log_errors.append("log: " + params["entry"].get("text", ""))
        elif method == "Network.requestWillBeSent":
            visit.requests.append(params.get("request", {}).get("url", ""))
    return visit


def screenshot_spread(png: bytes) -> tuple[float, float]:
    """(standard deviation of the grey levels, share of non-white pixels) of a PNG."""
    import io

    import matplotlib.image as mpimg
    import numpy as np

    image = mpimg.imread(io.BytesIO(png), format="png")[..., :3]
    grey = image.mean(axis=2)
    return float(np.std(grey)), float(np.mean(grey < 0.95))
