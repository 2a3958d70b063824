"""Seeded faults: repeatable decisions, the outage window, the counts."""

import dataclasses

import pytest

from sim.faults import FaultConfig, FaultPlan


def _decisions(cfg: FaultConfig, n: int = 2000):
    plan = FaultPlan(cfg)
    return [(plan.outbound(k), plan.inbound(k), plan.send_offset_s()) for k in range(n)], plan


def test_same_seed_same_faults_other_seed_other_faults():
    cfg = FaultConfig(
        drop_answers=0.1,
        drop_packets=0.05,
        duplicate_packets=0.05,
        reorder_packets=0.05,
        delay_answers_s=0.003,
        delay_fraction=0.2,
        send_jitter_s=50e-6,
        seed=7,
    )
    a, _ = _decisions(cfg)
    b, _ = _decisions(cfg)
    c, _ = _decisions(dataclasses.replace(cfg, seed=8))
    assert a == b and a != c


def test_fractions_come_out_near_their_rates():
    _, plan = _decisions(FaultConfig(drop_answers=0.1, drop_packets=0.05, seed=1), n=20000)
    assert plan.counts["dropped_answers"] == pytest.approx(0.1 * 20000, rel=0.1)
    assert plan.counts["dropped_packets"] == pytest.approx(0.05 * 20000, rel=0.1)


def test_outage_blocks_both_directions_for_exactly_its_cycles():
    plan = FaultPlan(FaultConfig(outage_start_cycle=10, outage_cycles=5))
    out = [plan.outbound(k) for k in range(20)]
    inbound = [plan.inbound(k) for k in range(20)]
    assert [k for k, o in enumerate(out) if o == "drop"] == list(range(10, 15))
    assert [k for k, d in enumerate(inbound) if d is None] == list(range(10, 15))
    assert plan.counts["outage_packets"] == 5 == plan.counts["outage_answers"]


def test_no_faults_no_draws():
    plan = FaultPlan(FaultConfig())
    state = plan._rng.getstate()
    assert all(plan.outbound(k) == "send" and plan.inbound(k) == 0.0 for k in range(100))
    assert plan.send_offset_s() == 0.0 and plan._rng.getstate() == state
    assert FaultConfig().describe() == "faults: none"


def test_bad_fractions_are_refused():
    with pytest.raises(ValueError):
        FaultConfig(drop_answers=1.5)
    with pytest.raises(ValueError):
        FaultConfig(outage_cycles=-1)
