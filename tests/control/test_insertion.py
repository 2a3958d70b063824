"""The insertion phase machine (issue #16), pure: its properties under any sequence of
measurements (hypothesis), and the transitions the task needs."""

from __future__ import annotations

from hypothesis import given
from hypothesis import settings as hsettings
from hypothesis import strategies as st

from fvs_rsi.config import InsertionConfig
from fvs_rsi.control.insertion import ORDER, InsertionMachine, Measure, Phase

CFG = InsertionConfig(enabled=True, aligned_s=0.02, dwell_s=0.02)
TAU = 0.004

measures = st.builds(
    Measure,
    trusted=st.booleans(),
    lateral_mm=st.sampled_from([0.0, 0.3, 1.0, 2.5, float("nan")]),
    axis_deg=st.sampled_from([0.0, 0.1, 0.3, 0.7]),
    at_goal=st.booleans(),
    hole_jumped=st.booleans(),
    blind_m=st.sampled_from([0.0, 0.3, 0.7]),
    path_fits=st.booleans(),
    hole_locked=st.booleans(),
)
# Mostly good cycles, so that runs get far into the task; some faults on the way.
steps = st.lists(
    st.one_of(
        st.just(Measure(True, 0.1, 0.05, at_goal=False)),
        st.just(Measure(True, 0.1, 0.05, at_goal=True)),
        measures,
        st.just("fault"),
    ),
    max_size=120,
)


def _run(seq: list) -> tuple[InsertionMachine, list[Phase]]:
    m = InsertionMachine(CFG)
    phases = []
    for k, item in enumerate(seq):
        now = k * TAU
        if item == "fault":
            m.fault(now, "internal fault")
            phases.append(m.phase)
        else:
            phases.append(m.update(now, item))
    return m, phases


def _rank(p: Phase) -> int:
    # approach and aligned share a rank: leaving the band before moving in goes back to the VS.
    return max(ORDER.index(p), 1) if p in (Phase.APPROACH, Phase.ALIGNED) else ORDER.index(p)


@hsettings(max_examples=400, deadline=None)
@given(steps)
def test_no_phase_is_entered_out_of_order(seq: list) -> None:
    m, phases = _run(seq)
    ranks = [_rank(p) for p in phases]
    assert ranks == sorted(ranks)
    seen = [p for p in ORDER if p in m.entered_s]
    times = [m.entered_s[p] for p in seen]
    assert times == sorted(times)  # each phase entered once, in ORDER


@hsettings(max_examples=400, deadline=None)
@given(steps)
def test_an_abort_always_retracts_and_done_only_after_retract_or_a_hard_fault(seq: list) -> None:
    m, phases = _run(seq)
    if m.reason is not None and m.hard_fault is None:
        assert Phase.RETRACT in m.entered_s
    for before, after in zip([Phase.APPROACH, *phases], phases, strict=False):
        if after is Phase.DONE and before is not Phase.DONE:
            assert before is Phase.RETRACT or m.hard_fault is not None
    if m.phase is Phase.DONE and m.hard_fault is None:
        assert Phase.RETRACT in m.entered_s


def _cycles(m: InsertionMachine, n: int, measure: Measure, t0: float) -> float:
    for k in range(n):
        m.update(t0 + k * TAU, measure)
    return t0 + n * TAU


GOOD = Measure(True, 0.2, 0.1)


def test_the_whole_task_in_order() -> None:
    m = InsertionMachine(CFG)
    t = _cycles(m, 3, Measure(True, 5.0, 1.0), 0.0)
    assert m.phase is Phase.APPROACH
    t = _cycles(m, 1, GOOD, t)
    assert m.phase is Phase.ALIGNED
    t = _cycles(m, 5, GOOD, t)  # aligned_s = 0.02 s = 5 cycles
    assert m.phase is Phase.INSERT
    t = _cycles(m, 1, Measure(True, 1.5, 0.4, at_goal=True), t)  # under the abort thresholds
    assert m.phase is Phase.DWELL
    t = _cycles(m, 6, GOOD, t)
    assert m.phase is Phase.RETRACT
    t = _cycles(m, 1, Measure(True, 0.2, 0.1, at_goal=True), t)
    assert m.phase is Phase.DONE and not m.aborted
    assert list(m.time_s(t)) == ["approach", "aligned", "insert", "dwell", "retract", "done"]


def test_leaving_the_band_before_aligned_s_restarts_the_count() -> None:
    m = InsertionMachine(CFG)
    t = _cycles(m, 3, GOOD, 0.0)
    t = _cycles(m, 1, Measure(True, 0.6, 0.1), t)  # 0.6 mm > aligned_mm
    assert m.phase is Phase.APPROACH
    t = _cycles(m, 4, GOOD, t)
    assert m.phase is Phase.ALIGNED
    _cycles(m, 2, GOOD, t)
    assert m.phase is Phase.INSERT
    # A doubtful pose never counts as aligned.
    m2 = InsertionMachine(CFG)
    _cycles(m2, 20, Measure(False, 0.0, 0.0), 0.0)
    assert m2.phase is Phase.APPROACH


def _inserting(cfg: InsertionConfig = CFG) -> tuple[InsertionMachine, float]:
    m = InsertionMachine(cfg)
    t = _cycles(m, 6, GOOD, 0.0)
    assert m.phase is Phase.INSERT
    return m, t


def test_each_abort_reason_retracts_with_it() -> None:
    cases = [
        (Measure(True, 2.1, 0.1), "lateral error 2.10 mm over max_lateral_mm 2"),
        (Measure(True, 0.2, 0.6), "axis error 0.60 deg over max_axis_deg 0.5"),
        (Measure(True, 0.2, 0.1, hole_jumped=True), "hole estimate jumped"),
        (Measure(True, 0.2, 0.1, blind_m=0.66), "vision lost for 0.660 m"),
    ]
    for measure, why in cases:
        m, t = _inserting()
        m.update(t, measure)
        assert m.phase is Phase.RETRACT and m.reason is not None and m.reason.startswith(why)
        m.update(t + TAU, Measure(True, 0.2, 0.1, at_goal=True))
        assert m.phase is Phase.DONE and m.reason.startswith(why)


def test_a_doubtful_cycle_does_not_abort_on_its_errors() -> None:
    m, t = _inserting()
    m.update(t, Measure(False, 9.0, 9.0))
    assert m.phase is Phase.INSERT and m.reason is None


def test_a_path_outside_the_envelope_aborts_before_moving_in() -> None:
    m = InsertionMachine(CFG)
    _cycles(m, 6, Measure(True, 0.2, 0.1, path_fits=False), 0.0)
    assert m.phase is Phase.RETRACT and not m.started
    assert m.reason == "planned insertion path leaves the POSCORR envelope"


def test_a_hard_fault_ends_at_once() -> None:
    m, t = _inserting()
    m.fault(t, "internal fault: the last check refused the step")
    assert m.phase is Phase.DONE and m.hard_fault is not None
    m.update(t + TAU, GOOD)
    assert m.phase is Phase.DONE


def test_it_waits_in_aligned_until_the_hole_is_locked() -> None:
    m = InsertionMachine(CFG)
    t = _cycles(m, 20, Measure(True, 0.2, 0.1, hole_locked=False), 0.0)  # 4 x aligned_s
    assert m.phase is Phase.ALIGNED and not m.started
    _cycles(m, 1, GOOD, t)
    assert m.phase is Phase.INSERT


@hsettings(max_examples=400, deadline=None)
@given(steps)
def test_insert_is_never_entered_on_a_cycle_without_a_lock(seq: list) -> None:
    m = InsertionMachine(CFG)
    for k, item in enumerate(seq):
        if item == "fault":
            m.fault(k * TAU, "internal fault")
            continue
        before = m.phase
        after = m.update(k * TAU, item)
        if after is Phase.INSERT and before is not Phase.INSERT:
            assert item.hole_locked


# The bounded waits: short timeouts, in cycles of TAU = 4 ms.
WAITS = InsertionConfig(
    enabled=True,
    aligned_s=0.02,
    dwell_s=0.02,
    approach_timeout_s=0.4,  # 100 cycles
    lock_timeout_s=0.2,  # 50 cycles
    stall_timeout_s=0.1,  # 25 cycles
)
UNLOCKED = Measure(True, 0.2, 0.1, hole_locked=False)


def test_a_lock_that_never_comes_gives_up_after_lock_timeout_s_without_moving_in() -> None:
    m = InsertionMachine(WAITS)
    t = _cycles(m, 50, UNLOCKED, 0.0)  # 0.196 s since reaching the band: still waiting
    assert m.phase is Phase.ALIGNED and m.reason is None
    _cycles(m, 2, UNLOCKED, t)
    assert m.phase is Phase.DONE and not m.started and m.hard_fault is None
    assert m.reason == (
        "hole not locked within lock_timeout_s 0.2 s at the standoff "
        "(its estimates there did not agree)"
    )
    assert Phase.RETRACT in m.entered_s  # an abort, as every other one: through the retract
    assert m.session_restarted(t + 1.0)  # the tool never went in: a new session may start over


def test_a_tool_that_keeps_leaving_the_band_gives_up_after_lock_timeout_s() -> None:
    # In and out of the band every other cycle (a flickering detector): the count of aligned_s
    # restarts each time, but the lock's wait runs from first reaching the band.
    m = InsertionMachine(WAITS)
    t = 0.0
    for k in range(60):
        t = _cycles(m, 1, GOOD if k % 2 == 0 else Measure(True, 0.6, 0.1), t)
        if k < 50:
            assert m.phase in (Phase.APPROACH, Phase.ALIGNED)
    assert m.phase is Phase.DONE and not m.started
    assert m.reason is not None and m.reason.endswith("(the tool kept leaving the aligned band)")


def test_an_approach_that_never_aligns_gives_up_after_approach_timeout_s() -> None:
    m = InsertionMachine(WAITS)
    t = _cycles(m, 100, Measure(False, 9.0, 9.0), 0.0)
    assert m.phase is Phase.APPROACH
    _cycles(m, 2, Measure(False, 9.0, 9.0), t)
    assert m.phase is Phase.DONE and not m.started
    assert m.reason == "not aligned within approach_timeout_s 0.4 s"
    # Also with no measurement at all (no hole pose ever: the hook calls only expire).
    m2 = InsertionMachine(WAITS)
    for k in range(102):
        m2.expire(k * TAU)
    assert m2.phase is Phase.DONE and m2.reason == "not aligned within approach_timeout_s 0.4 s"


def test_the_approach_timeout_stops_counting_once_aligned() -> None:
    m = InsertionMachine(WAITS)
    t = _cycles(m, 90, Measure(True, 5.0, 1.0), 0.0)
    t = _cycles(m, 40, UNLOCKED, t)  # 0.52 s since the approach began, 0.16 s aligned
    assert m.phase is Phase.ALIGNED and m.reason is None
    _cycles(m, 1, GOOD, t)
    assert m.phase is Phase.INSERT


def test_a_new_session_starts_the_waits_again() -> None:
    m = InsertionMachine(WAITS)
    t = _cycles(m, 45, UNLOCKED, 0.0)
    assert not m.session_restarted(t)  # still before moving in: approach again
    t = _cycles(m, 45, UNLOCKED, t + 5.0)  # 5 s later: the old waits would have run out
    assert m.phase is Phase.ALIGNED and m.reason is None


DOUBT = Measure(False, 0.0, 0.0)


def test_doubtful_cycles_holding_the_insert_for_stall_timeout_s_abort_into_the_retract() -> None:
    m, t = _inserting(WAITS)
    t = _cycles(m, 25, DOUBT, t)  # 0.096 s of doubt: the path brakes, the task waits
    assert m.phase is Phase.INSERT and m.reason is None
    t = _cycles(m, 1, GOOD, t)  # one trusted cycle: the count starts over
    t = _cycles(m, 25, DOUBT, t)
    assert m.phase is Phase.INSERT
    t = _cycles(m, 2, DOUBT, t)
    assert m.phase is Phase.RETRACT and m.hard_fault is None
    assert m.reason == "insert held by doubtful cycles for stall_timeout_s 0.1 s"
    # The retract gets its own stall_timeout_s; held longer, the task ends as a fault (the tool
    # may still be in the hole), not as a finished retract.
    t = _cycles(m, 25, DOUBT, t)
    assert m.phase is Phase.RETRACT
    _cycles(m, 2, DOUBT, t)
    assert m.phase is Phase.DONE and not m._retracted
    assert m.hard_fault == "retract held by doubtful cycles for stall_timeout_s 0.1 s"
    assert not m.session_restarted(t + 1.0)  # stays stopped: take the tool out by hand


def test_a_retract_that_arrives_on_a_doubtful_cycle_is_done_not_stalled() -> None:
    m, t = _inserting(WAITS)
    t = _cycles(m, 1, Measure(True, 0.2, 0.1, at_goal=True), t)
    t = _cycles(m, 6, GOOD, t)
    assert m.phase is Phase.RETRACT
    t = _cycles(m, 25, DOUBT, t)
    _cycles(m, 1, Measure(False, 0.0, 0.0, at_goal=True), t + 1.0)
    assert m.phase is Phase.DONE and m.hard_fault is None and m.reason is None


@hsettings(max_examples=300, deadline=None)
@given(
    st.lists(st.one_of(st.just(GOOD), st.just(UNLOCKED), st.just(DOUBT), measures), max_size=250)
)
def test_no_wait_outlasts_its_timeout(seq: list) -> None:
    # 10 ms a cycle, up to 2.5 s: far past every timeout of WAITS.
    dt = 0.01
    m = InsertionMachine(WAITS)
    doubtful_since: float | None = None
    for k, measure in enumerate(seq):
        now = k * dt
        before = m.phase
        phase = m.update(now, measure)
        if phase in (Phase.APPROACH, Phase.ALIGNED):  # approach ≤ 0.4 s, then the lock ≤ 0.2 s
            assert now <= WAITS.approach_timeout_s + WAITS.lock_timeout_s + dt
        if phase is not before or measure.trusted:
            doubtful_since = None
        elif phase in (Phase.INSERT, Phase.DWELL, Phase.RETRACT):
            doubtful_since = now if doubtful_since is None else doubtful_since
            assert now - doubtful_since <= WAITS.stall_timeout_s + dt
