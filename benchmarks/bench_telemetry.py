"""Does the telemetry cost the 4 ms loop anything? The same closed loop with it off and on.

Per run (default 3 runs of 30 s, the two conditions alternating so that both meet the same
machine load): `fvs-rsi demo`'s loop (the bundled emulator in its own process, the service in
this process on uvloop, the synthetic D435 in its worker) with telemetry off, then on (the MCAP
recording of every channel at the [telemetry] rates and the Foxglove live view with a viewer
connected and subscribed to every channel). Printed per run and as medians: late cycles as the
emulator counts them, the answer time as the emulator sees it (rtt p50/p99/max), the service's
own answer time p99, and with telemetry on the longest pump and the messages sent.
Targets (issue 15): no more late cycles with telemetry on, rtt p99 within 10 %.

    python benchmarks/bench_telemetry.py [--seconds 30] [--runs 3] [--realtime-priority 10]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing as mp
import statistics
import tempfile
from pathlib import Path
from typing import Any

import uvloop
import websockets

from fvs_rsi.child_lifetime import die_with_parent
from fvs_rsi.logs import configure_logging
from fvs_rsi.service.bundled import demo_settings, run_demo
from fvs_rsi.service.runner import Service


def _viewer_process(port: int, received: Any) -> None:
    """A viewer in its own process (as Foxglove would be), subscribed to every channel,
    reading everything it is sent; the count goes into ``received``."""
    die_with_parent()

    async def view() -> None:
        url = f"ws://127.0.0.1:{port}"
        async with websockets.connect(url, subprotocols=["foxglove.sdk.v1"]) as ws:  # type: ignore[list-item]
            subscribed = False
            async for msg in ws:
                if isinstance(msg, bytes):
                    received.value += 1
                elif not subscribed:
                    m = json.loads(msg)
                    if m["op"] == "advertise" and len(m["channels"]) == 8:
                        subs = [{"id": c["id"], "channelId": c["id"]} for c in m["channels"]]
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                        subscribed = True

    asyncio.run(view())


async def _run(seconds: float, out: Path, priority: int, telemetry: bool) -> dict[str, Any]:
    settings = demo_settings(realtime_priority=priority)
    record = None
    viewer = None
    if telemetry:
        record = out / "run.mcap"
        live = settings.telemetry.model_copy(update={"live": True, "live_port": 0})
        settings = settings.model_copy(update={"telemetry": live})
    ctx = mp.get_context("spawn")
    received = ctx.Value("q", 0, lock=False)

    def progress(service: Service, _elapsed_s: float) -> None:
        nonlocal viewer
        if telemetry and viewer is None and service.publisher is not None:
            port = service.publisher.live_port
            viewer = ctx.Process(target=_viewer_process, args=(port, received), daemon=True)
            viewer.start()

    demo = await run_demo(settings, seconds, out, on_progress=progress, record=record)
    if viewer is not None:
        viewer.terminate()
        viewer.join()
    emu = dict(demo.emulator_summary)
    totals = demo.service.totals()
    emu["service_answer_us"] = totals["answer_us"]
    emu["telemetry"] = totals["telemetry"]
    emu["viewer_messages"] = received.value
    return emu


def _row(name: str, emu: dict[str, Any]) -> str:
    r = emu["rtt_us"]
    text = (
        f"{name:<14} cycles {emu['cycles']:>6}  late {emu['late']:>4}  rtt_us p50 "
        f"{r['p50']:>7.1f}  p99 {r['p99']:>7.1f}  max {r['max']:>8.1f}  service p99 "
        f"{emu['service_answer_us']['p99']:>7.1f}"
    )
    t = emu.get("telemetry")
    if t:
        text += (
            f"  pump ms p50 {t['pump_ms_p50']:.2f} p99 {t['pump_ms_p99']:.2f} max "
            f"{t['pump_ms_max']:.2f}  messages {t['messages']}"
            f"  viewer got {emu['viewer_messages']}"
        )
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument(
        "--realtime-priority",
        type=int,
        default=10,
        help="SCHED_FIFO for the service (emulator +10) where permitted; 0 = off",
    )
    args = parser.parse_args()
    configure_logging("json", "warning")
    results: dict[str, list[dict[str, Any]]] = {"telemetry off": [], "telemetry on": []}
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(args.runs):
            for name in results:
                out = Path(tmp) / f"{run}-{name.replace(' ', '-')}"
                out.mkdir()
                emu = uvloop.run(
                    _run(args.seconds, out, args.realtime_priority, name == "telemetry on")
                )
                results[name].append(emu)
                print(f"run {run + 1}: {_row(name, emu)}", flush=True)
    print(f"\nmedians of {args.runs} runs:")
    med: dict[str, dict[str, float]] = {}
    for name, runs in results.items():
        med[name] = {
            "late": statistics.median(r["late"] for r in runs),
            "p50": statistics.median(r["rtt_us"]["p50"] for r in runs),
            "p99": statistics.median(r["rtt_us"]["p99"] for r in runs),
            "max": statistics.median(r["rtt_us"]["max"] for r in runs),
        }
        m = med[name]
        print(
            f"{name:<14} late {m['late']:>5}  rtt_us p50 {m['p50']:>7.1f}  p99 {m['p99']:>7.1f}"
            f"  max {m['max']:>8.1f}"
        )
    on, off = med["telemetry on"], med["telemetry off"]
    print(
        f"telemetry on / off: late {on['late']:g} vs {off['late']:g}, "
        f"rtt p99 ratio {on['p99'] / off['p99']:.3f}"
    )


if __name__ == "__main__":
    main()
