"""Commands otherwise untested through the command line: `stickles devices`
and `stickles bench`, their outputs checked against pyopencl and the JSON's
own samples."""

import json

import pyopencl as cl
import pytest
from helpers import run_cli

from stickles.engines import icd


def test_devices_lists_every_opencl_device_as_platform_colon_device(capsys):
    code, out, err = run_cli(capsys, "devices")
    assert code in (0, None), err
    expected = [
        f"{p}:{d}  {dev.name} ({plat.name})"
        for p, plat in enumerate(cl.get_platforms())
        for d, dev in enumerate(plat.get_devices())
    ] + [f"not loaded: {why}" for why in icd.problems()]
    assert expected and out.splitlines() == expected


def test_bench_reports_each_engine_and_batch_from_its_timed_runs(capsys, tmp_path):
    path = tmp_path / "bench.json"
    code, out, err = run_cli(
        capsys,
        "bench",
        "--batch",
        "8,16",
        "--frames",
        "20",
        "--engines",
        "opencl-f32,numpy",
        "--repeat",
        "2",
        "--json",
        path,
    )
    assert code in (0, None), err
    report = json.loads(path.read_text())
    s = report["settings"]
    assert (s["batches"], s["frames"], s["engines"], s["repeat"]) == (
        [8, 16],
        20,
        ["opencl-f32", "numpy"],
        2,
    )
    rows = {(r["engine"], r["batch"]): r for r in report["results"]}
    assert set(rows) == {(e, b) for e in ("opencl-f32", "numpy") for b in (8, 16)}
    for (_, batch), r in rows.items():
        assert r["frames_timed"] == 20
        frames = batch * r["frames_timed"] / 1e6  # million stickle-frames a run
        wall, rate = r["wall_seconds"], r["msfps"]
        assert rate["min"] == pytest.approx(frames / wall["max"])
        assert rate["max"] == pytest.approx(frames / wall["min"])
        assert wall["min"] <= wall["median"] <= wall["max"]
    for batch in (8, 16):
        cl_row, np_row = rows["opencl-f32", batch], rows["numpy", batch]
        assert cl_row["ratio_to_numpy"] == pytest.approx(
            cl_row["msfps"]["median"] / np_row["msfps"]["median"]
        )
        assert cl_row["kernel_seconds"]["max"] <= cl_row["wall_seconds"]["max"]
    table = [line for line in out.splitlines() if line.startswith("│ ")]
    assert [line.split("│")[1:3] for line in table][:4] == [
        [f" {e:<10} ", f" {b:>5} "] for b in (8, 16) for e in ("opencl-f32", "numpy")
    ]
