"""The simulator's clock: one step per advance, never zero, never backwards."""
import pytest

from sim_bridge.sim_clock import NS_PER_S, SIM_EPOCH_NS, SimClock


def test_the_clock_starts_after_zero_and_moves_a_step_per_advance():
    clock = SimClock(0.008)
    assert clock.now_ns == SIM_EPOCH_NS > 0          # zero would read as "unstamped"
    assert clock.advance() == SIM_EPOCH_NS + 8_000_000
    assert clock.advance(3) == SIM_EPOCH_NS + 32_000_000 == clock.now_ns
    assert clock.advance(0) == clock.now_ns            # standing still while a step waits for its plan


def test_a_thousand_steps_of_a_hundredth_are_ten_seconds_exactly():
    clock = SimClock(0.01, epoch_ns=0)
    for _ in range(1000):
        clock.advance()
    assert clock.now_ns == 10 * NS_PER_S               # whole nanoseconds per step: no float drift


@pytest.mark.parametrize("dt, match", [(0.0, "must be positive"), (-0.01, "must be positive"),
                                       (float("nan"), "must be positive"), (1e-12, "1 ns resolution")])
def test_a_step_the_clock_cannot_keep_is_refused_by_name(dt, match):
    with pytest.raises(ValueError, match=match):
        SimClock(dt)


def test_time_does_not_run_backwards():
    with pytest.raises(ValueError, match="does not run backwards"):
        SimClock(0.01).advance(-1)
