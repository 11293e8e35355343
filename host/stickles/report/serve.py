"""`stickles sweep serve DB`: a live page of a sweep, read from its results
file while the sweep runs (or after), on 127.0.0.1 by default; another
address than loopback only with `allow_remote` (anyone reaching it reads the
page, and each replay route re-simulates a generation on this machine).

Routes, and nothing else (GET and HEAD only; no file is served by path):

    /                        the page (dashboard.html: script and style inline,
                             no network beyond these routes)
    /data.json               `stickles sweep status --json`'s object, the
                             cells' best so far, the figures' version and,
                             given a claims file, the claims' table
                             (stickles.report.live)
    /figure7.png             the faceted Figure 7 of the finished runs
    /summary.png             the summary figure of the finished runs
    /qd.png                  coverage and QD score by evaluations of the
                             finished quality-diversity runs, every cell's
    /archive/N.png           the N-th such cell's archive heatmap (all its
                             seeds merged; data.json's `archives` names them)
    /replay/RUN/GEN          the replay page of run RUN's generation GEN best
    /favicon.ico             nothing (204), for the browsers that ask

Every request opens the file read-only anew, so the page follows the sweep
to its end and on to another sweep's file put in its place; a file that is
not (or no longer) a results file is an error line on the page. The figures
are drawn once per number of finished runs. Every request is answered: what
cannot be shown is a 404 with one `error:` line as its body, and a failure
while building an answer a 500 with one such line (also written on stderr),
never a dropped connection.
"""

import http.server
import ipaddress
import json
import re
import socket
import sys
import threading
import urllib.parse
from io import BytesIO
from pathlib import Path
from typing import Any

from ..claims.parse import load_claims
from ..errors import StickleError
from ..figures.facets import facet_figure
from ..figures.summary import summary_figure
from ..labels import cell_label
from ..ranges import check_option
from ..replay.from_run import run_scenes
from ..replay.page import page_html
from ..results.store import Store, open_store
from ..sweep.store import SweepRecord, one_sweep
from .archives import archive_cells, heatmap, progress
from .live import LiveClaims
from .results import progress_cells, stored_runs
from .status import status_of

PAGE = Path(__file__).with_name("dashboard.html")
REPLAY = re.compile(r"/replay/([0-9a-f]{1,64})/([0-9]{1,9})")
ARCHIVE = re.compile(r"/archive/([0-9]{1,4})\.png")
HOST = "127.0.0.1"
PORT = 8765
LOOPBACK_NAMES = ("localhost",)


def _cells(record: SweepRecord, runs: list) -> list[dict[str, Any]]:
    """Each cell's seeds done, and its best so far (any run, finished or
    not) with the run and generation that reached it."""
    out = []
    for cell in record.spec.cells():
        mine = [r for r in runs if r.cell == cell]
        done = [r for r in mine if r.info.status == "done"]
        row: dict[str, Any] = {
            "cell": cell_label(cell),
            "seeds_done": len(done),
            "seeds": len(record.spec.seeds),
            "best_so_far": None,
            "run_id": None,
            "generation": None,
        }
        for r in mine:
            if r.generations and (
                row["best_so_far"] is None or r.best.max() > row["best_so_far"]
            ):
                gen = int(r.best.argmax())
                row.update(
                    best_so_far=float(r.best[gen]), run_id=r.run_id, generation=gen
                )
        out.append(row)
    return out


class Dashboard:
    """What the routes show of results file `db` (sweep: a name, for a file
    holding several; claims: a claims file, whose verdicts the page shows)."""

    def __init__(
        self, db: Path, sweep: str | None = None, claims: str | Path | None = None
    ):
        self.db, self.sweep = db, sweep
        self.claims = None if claims is None else LiveClaims(load_claims(claims))
        self._figures: dict[str, tuple[tuple, bytes]] = {}
        self._lock = threading.Lock()
        self._cache: dict = {}
        with open_store(db) as store:  # refused now, with one line, if not one
            one_sweep(store, sweep)

    def _open(self) -> tuple[Store, SweepRecord]:
        store = open_store(self.db)
        try:
            return store, one_sweep(store, self.sweep)
        except BaseException:
            store.close()
            raise

    def data(self) -> dict[str, Any]:
        try:
            status = status_of(self.db, self._cache)
            store, record = self._open()
            with store:
                runs = stored_runs(store, record)
                finished = [r for r in runs if r.info.status == "done"]
                archives = archive_cells(store, record.sweep_id, finished)
                live = self.claims
                claims = live.view(store, record, runs) if live is not None else None
        except StickleError as e:
            return {"error": str(e)}
        return {
            "error": None,
            "status": status,
            "sweep": record.name,
            "cells": _cells(record, runs),
            "figures": f"{record.sweep_id}-{len(finished)}",
            "archives": [c.label for c in archives],
            "claims": claims,
        }

    def figure(self, name: str) -> bytes:
        """figure7, summary, qd or archive-N as PNG bytes, drawn again only
        when the finished runs change."""
        store, record = self._open()
        with store:
            runs = [r for r in stored_runs(store, record) if r.info.status == "done"]
            qd = (
                []
                if name in ("figure7", "summary")
                else archive_cells(store, record.sweep_id, runs)
            )
        i = int(name.split("-")[1]) if name.startswith("archive-") else 0
        if name == "qd" and not qd:
            raise StickleError(
                f"sweep {record.name}: no finished quality-diversity run, so no "
                "archive to draw"
            )
        if name.startswith("archive-") and i >= len(qd):
            raise StickleError(f"no archive {i}: the finished runs have {len(qd)}")
        key = (record.sweep_id, tuple(r.run_id for r in runs))
        with self._lock:
            cached = self._figures.get(name)
            if cached is not None and cached[0] == key:
                return cached[1]
            title = f"{record.name}: "
            if name == "figure7":
                curves = [(r.cell, r.best) for r in runs]
                fig = facet_figure(record.spec.axes, curves, "best", title)
            elif name == "qd":
                fig = progress(qd)
            elif name.startswith("archive-"):
                fig = heatmap(qd[i])
            else:
                cells = progress_cells(record, runs)
                fig = summary_figure(
                    record.spec.axes, [(c.cell, c.stats) for c in cells], title
                )
            buf = BytesIO()
            fig.savefig(buf, format="png")
            self._figures[name] = (key, buf.getvalue())
            return self._figures[name][1]

    def replay(self, run_id: str, gen: int) -> str:
        with open_store(self.db) as store:
            if not store.has_run(run_id):
                raise StickleError(f"{self.db}: no run {run_id!r}")
        setup, scenes, _ = run_scenes(self.db, str(gen), 1, run_id)
        title = f"stickles replay: run {run_id[:8]}, generation {gen}"
        return page_html(scenes, setup.world, setup.body, title)


CSP = (
    "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; "
    "img-src 'self'; connect-src 'self'"
)


TEXT = "text/plain; charset=utf-8"


def one_line(text: str) -> bytes:
    """An error's text as one line of UTF-8 (its line breaks as spaces)."""
    return " ".join(text.splitlines()).encode()


def answer(board: Dashboard, path: str) -> tuple[int, str, bytes]:
    """(status, content type, body) of a GET of `path`; a StickleError when
    what it names cannot be shown."""
    if path == "/favicon.ico":
        return 204, "image/x-icon", b""
    if path == "/":
        return 200, "text/html; charset=utf-8", PAGE.read_bytes()
    if path == "/data.json":
        return 200, "application/json", json.dumps(board.data()).encode()
    if path in ("/figure7.png", "/summary.png", "/qd.png"):
        return 200, "image/png", board.figure(path[1:-4])
    if m := ARCHIVE.fullmatch(path):
        return 200, "image/png", board.figure(f"archive-{int(m.group(1))}")
    if m := REPLAY.fullmatch(path):
        html = board.replay(m.group(1), int(m.group(2)))
        return 200, "text/html; charset=utf-8", html.encode()
    return 404, TEXT, one_line(f"no such page: {path}")


def handler(board: Dashboard) -> type[http.server.BaseHTTPRequestHandler]:
    class Handler(http.server.BaseHTTPRequestHandler):
        server_version = "stickles"

        def log_message(self, format: str, *args) -> None:
            pass

        def _send(self, code: int, kind: str, body: bytes) -> None:
            self.send_response(code)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.send_header("Content-Security-Policy", CSP)
            self.send_header("X-Content-Type-Options", "nosniff")
            self.end_headers()
            if self.command != "HEAD":
                try:
                    self.wfile.write(body)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the browser went on (a figure replaced, a tab closed)

        def do_HEAD(self) -> None:
            self.do_GET()

        def do_GET(self) -> None:
            path = urllib.parse.urlsplit(self.path).path
            try:
                code, kind, body = answer(board, path)
            except StickleError as e:
                code, kind, body = 404, TEXT, one_line(f"error: {e}")
            except Exception as e:  # a failure of its own: said, not dropped
                line = one_line(f"error: {path}: {type(e).__name__}: {e}")
                print(line.decode(), file=sys.stderr, flush=True)
                code, kind, body = 500, TEXT, line
            self._send(code, kind, body)

    return Handler


def is_loopback(host: str) -> bool:
    """Whether `host` names this machine only (127.0.0.0/8, ::1, localhost)."""
    if host.lower() in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class _Server6(http.server.ThreadingHTTPServer):
    address_family = socket.AF_INET6


def make_server(
    db: Path,
    host: str = HOST,
    port: int = PORT,
    sweep: str | None = None,
    claims: str | Path | None = None,
    allow_remote: bool = False,
) -> http.server.ThreadingHTTPServer:
    """The dashboard's server (not yet serving); refuses, with one line, a
    port outside 0..65535, a host other than loopback unless
    `allow_remote`, a file that is not a sweep's results file, a bad claims
    file (a path or a shipped name) or an address it cannot take."""
    check_option("--port", port)
    if not allow_remote and not is_loopback(host):
        raise StickleError(
            f"--host {host!r} is not this machine's loopback: anyone reaching it "
            "would read the page, and each replay link re-simulates a run on "
            "this machine; give --allow-remote to serve it there"
        )
    board = Dashboard(db, sweep, claims)
    kind = _Server6 if ":" in host else http.server.ThreadingHTTPServer
    try:
        server = kind((host, port), handler(board))
    except OSError as e:
        why = e.strerror or str(e)
        raise StickleError(f"cannot serve on {host}:{port}: {why}") from None
    except (ValueError, OverflowError) as e:
        raise StickleError(f"cannot serve on {host!r}:{port}: {e}") from None
    server.daemon_threads = True
    return server
