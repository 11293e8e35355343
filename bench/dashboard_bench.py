"""The live page's poll payload and render time on the paper sweep's size
(not a test).

    python bench/dashboard_bench.py [--screenshot docs/img/dashboard.png]

Writes a synthetic results file of the paper sweep (400 runs of 30
generations; tests/synthetic.py, through the file's one writer: each run's
best a seeded random walk, nothing simulated) half way: 200 runs done, 128
running at generation 12, 72 not started. Serves it (`stickles serve`'s
server, in this process) and prints the bytes of the page's first poll
(data.json and every page of runs.json) and of a steady poll after the 128
running runs wrote one generation more (and of one after all 400 runs,
running in lockstep at generation 15, wrote one more), then opens the page in headless
Chromium (tests/cdp.py) and prints the time the page took to draw
everything (its `drawn in` figure) after each. With --screenshot, saves a
PNG of the page's top after the second poll.
"""

import argparse
import json
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "host"), str(ROOT / "tests")]

from cdp import Browser, find_chromium  # noqa: E402
from synthetic import SyntheticSweep  # noqa: E402

from stickles.report.board import CURSOR_SLACK  # noqa: E402
from stickles.report.serve import make_server  # noqa: E402
from stickles.sweep.spec import load_sweep  # noqa: E402


def poll(base: str, since: str) -> tuple[int, int, str]:
    """One poll as the page makes it: (bytes, requests, the next cursor)."""
    q = urllib.parse.quote
    with urllib.request.urlopen(f"{base}data.json?since={q(since)}") as r:
        body = r.read()
    size, requests, cursor = len(body), 1, json.loads(body)["cursor"]
    after, more = "", True
    while more:
        url = f"{base}runs.json?since={q(since)}&after={q(after)}"
        with urllib.request.urlopen(url) as r:
            body = r.read()
        page = json.loads(body)
        size, requests = size + len(body), requests + 1
        after, more = page["after"], page["more"]
    return size, requests, cursor


def drawn(page, after: float) -> float:
    """The page's draw time (ms) of its first poll that ended after `after`."""
    page.evaluate("window.drawnMs = undefined")
    ms = page.wait_for(
        f"Date.now() > {after * 1000} && window.drawnMs !== undefined"
        " && window.drawnMs",
        120,
    )
    return float(ms)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--screenshot", type=Path, help="where to save a PNG")
    args = parser.parse_args()
    sweep = load_sweep("paper")
    runs = list(sweep.runs)
    with tempfile.TemporaryDirectory() as tmp:
        db = Path(tmp) / "paper.db"
        writer = SyntheticSweep(db, sweep, seed=1)
        writer.start(runs[:328])
        writer.grow(runs[:200], 30)
        writer.grow(runs[200:328], 12)
        server = make_server(db, port=0)
        threading.Thread(target=server.serve_forever, daemon=True).start()
        base = f"http://127.0.0.1:{server.server_address[1]}/"
        time.sleep(CURSOR_SLACK + 1)  # the runs done are no longer news
        first, n, cursor = poll(base, "")
        print(f"first poll: {first / 1e3:.0f} kB in {n} requests")
        writer.grow(runs[200:328], 1)
        steady, n, _ = poll(base, cursor)
        print(f"steady poll, 128 runs one generation on: {steady / 1e3:.0f} kB in {n}")
        lockstep = Path(tmp) / "lockstep.db"
        every = SyntheticSweep(lockstep, sweep, seed=2)
        every.start(runs)
        every.grow(runs, 15)
        other = make_server(lockstep, port=0)
        threading.Thread(target=other.serve_forever, daemon=True).start()
        there = f"http://127.0.0.1:{other.server_address[1]}/"
        time.sleep(CURSOR_SLACK + 1)
        _, _, cursor = poll(there, "")
        every.grow(runs, 1)
        steady, n, _ = poll(there, cursor)
        print(f"steady poll, all 400 running in lockstep: {steady / 1e3:.0f} kB in {n}")
        other.shutdown()
        other.server_close()
        every.close()
        exe = find_chromium()
        if exe is None:
            sys.exit("no Chromium: apt-get install chromium")
        with tempfile.TemporaryDirectory() as profile:
            browser = Browser(exe, profile)
            try:
                page = browser.open(base, (1280, 1000))
                print(f"page's first draw: {drawn(page, time.time()):.0f} ms")
                time.sleep(1.1)
                writer.grow(runs[200:328], 1)
                print(f"page's draw after a poll: {drawn(page, time.time()):.0f} ms")
                if args.screenshot:
                    args.screenshot.write_bytes(page.screenshot())
                    print(f"wrote {args.screenshot}")
            finally:
                browser.close()
        server.shutdown()
        server.server_close()
        writer.close()


if __name__ == "__main__":
    main()
