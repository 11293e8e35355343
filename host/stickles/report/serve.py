"""`stickles sweep serve DB`: a live page of a sweep, read from its results
file while the sweep runs (or after), on 127.0.0.1 by default.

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
are drawn once per number of finished runs.
"""

import http.server
import json
import re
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
                i = int(name.split("-")[1])
                if i >= len(qd):
                    raise StickleError(
                        f"no archive {i}: the finished runs have {len(qd)}"
                    )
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

        def _text(self, code: int, text: str) -> None:
            self._send(code, "text/plain; charset=utf-8", text.encode())

        def do_HEAD(self) -> None:
            self.do_GET()

        def do_GET(self) -> None:
            path = urllib.parse.urlsplit(self.path).path
            try:
                if path == "/favicon.ico":
                    self._send(204, "image/x-icon", b"")
                elif path == "/":
                    self._send(200, "text/html; charset=utf-8", PAGE.read_bytes())
                elif path == "/data.json":
                    body = json.dumps(board.data()).encode()
                    self._send(200, "application/json", body)
                elif path in ("/figure7.png", "/summary.png", "/qd.png"):
                    self._send(200, "image/png", board.figure(path[1:-4]))
                elif m := ARCHIVE.fullmatch(path):
                    png = board.figure(f"archive-{int(m.group(1))}")
                    self._send(200, "image/png", png)
                elif m := REPLAY.fullmatch(path):
                    html = board.replay(m.group(1), int(m.group(2)))
                    self._send(200, "text/html; charset=utf-8", html.encode())
                else:
                    self._text(404, f"no such page: {path}")
            except StickleError as e:
                self._text(404, f"error: {e}")

    return Handler


def make_server(
    db: Path,
    host: str = HOST,
    port: int = PORT,
    sweep: str | None = None,
    claims: str | Path | None = None,
) -> http.server.ThreadingHTTPServer:
    """The dashboard's server (not yet serving); refuses, with one line, a
    file that is not a sweep's results file, a bad claims file (a path or a
    shipped name) or an address it cannot take."""
    board = Dashboard(db, sweep, claims)
    try:
        server = http.server.ThreadingHTTPServer((host, port), handler(board))
    except OSError as e:
        raise StickleError(f"cannot serve on {host}:{port}: {e.strerror}") from None
    server.daemon_threads = True
    return server
