"""A headless Chromium driven over the DevTools protocol on a pipe (no sockets).

Chromium's `--remote-debugging-pipe` reads commands on fd 3 and writes replies
and events on fd 4, each a JSON message ended by a NUL byte.
"""

import base64
import fcntl
import io
import json
import os
import queue
import shutil
import subprocess
import threading
import time

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--remote-debugging-pipe",
)


def find_chromium() -> str | None:
    """The Chromium executable, or None where none is installed."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


class Page:
    """One tab, with the console errors and network requests it produced."""

    def __init__(self, browser: "Browser", session: str):
        self.browser = browser
        self.session = session
        self.errors: list[str] = []
        self.requests: list[str] = []

    def call(self, method: str, **params):
        return self.browser.call(method, params, self.session)

    def evaluate(self, expression: str):
        """The JSON value of a JS expression (promises awaited)."""
        reply = self.call(
            "Runtime.evaluate",
            expression=expression,
            returnByValue=True,
            awaitPromise=True,
        )
        if "exceptionDetails" in reply:
            raise RuntimeError(f"{expression}: {reply['exceptionDetails']}")
        return reply["result"].get("value")

    def wait_for(self, expression: str, timeout: float = 20.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            value = self.evaluate(expression)
            if value:
                return value
            time.sleep(0.05)
        raise TimeoutError(f"{expression} still false after {timeout} s")

    def screenshot(self) -> bytes:
        """A PNG of the viewport."""
        return base64.b64decode(
            self.call("Page.captureScreenshot", format="png")["data"]
        )

    def note(self, event: dict) -> None:
        method, params = event["method"], event.get("params", {})
        if method == "Runtime.exceptionThrown":
            self.errors.append(json.dumps(params["exceptionDetails"])[:500])
        elif method == "Runtime.consoleAPICalled" and params["type"] in (
            "error",
            "assert",
        ):
            self.errors.append(json.dumps(params["args"])[:500])
        elif method == "Log.entryAdded" and params["entry"]["level"] == "error":
            self.errors.append(params["entry"]["text"])
        elif method == "Network.requestWillBeSent":
            self.requests.append(params["request"]["url"])


class Browser:
    """A Chromium process; `open(url, size)` gives a loaded Page."""

    def __init__(self, executable: str, profile: str):
        cmd_in, self._cmd_out = os.pipe()  # we write, Chromium reads fd 3
        self._reply_in, reply_out = os.pipe()  # Chromium writes fd 4, we read

        def wire():
            a = fcntl.fcntl(cmd_in, fcntl.F_DUPFD, 10)
            b = fcntl.fcntl(reply_out, fcntl.F_DUPFD, 10)
            os.dup2(a, 3)
            os.dup2(b, 4)

        self.proc = subprocess.Popen(
            [executable, *FLAGS, f"--user-data-dir={profile}", "about:blank"],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            close_fds=False,
            preexec_fn=wire,
        )
        os.close(cmd_in)
        os.close(reply_out)
        self._next = 0
        self._replies: queue.Queue = queue.Queue()
        self._pages: dict[str, Page] = {}
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        buf = io.BytesIO()
        with os.fdopen(self._reply_in, "rb", buffering=0) as pipe:
            while chunk := pipe.read(1 << 16):
                *done, rest = (buf.getvalue() + chunk).split(b"\0")
                buf = io.BytesIO()
                buf.write(rest)
                for raw in done:
                    msg = json.loads(raw)
                    if "id" in msg:
                        self._replies.put(msg)
                    elif msg.get("sessionId") in self._pages:
                        self._pages[msg["sessionId"]].note(msg)
        self._replies.put(None)

    def call(self, method: str, params: dict | None = None, session=None) -> dict:
        self._next += 1
        msg = {"id": self._next, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._cmd_out, json.dumps(msg).encode() + b"\0")
        while True:
            reply = self._replies.get(timeout=30)
            if reply is None:
                raise RuntimeError("Chromium closed the DevTools pipe")
            if reply["id"] == self._next:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]

    def open(self, url: str, size: tuple[int, int]) -> Page:
        """A new tab of `size` (width, height) CSS pixels that has loaded `url`."""
        target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.call(
            "Target.attachToTarget", {"targetId": target, "flatten": True}
        )["sessionId"]
        page = Page(self, session)
        self._pages[session] = page
        for domain in ("Runtime", "Log", "Network", "Page"):
            page.call(f"{domain}.enable")
        width, height = size
        page.call(
            "Emulation.setDeviceMetricsOverride",
            width=width,
            height=height,
            deviceScaleFactor=1,
            mobile=False,
        )
        page.call("Page.navigate", url=url)
        page.wait_for(
            "location.protocol !== 'about:' && document.readyState === 'complete'"
        )
        return page

    def close(self) -> None:
        try:
            self.call("Browser.close")
        except (RuntimeError, queue.Empty, OSError):
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._cmd_out)
