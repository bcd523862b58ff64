//! Laser safety in the firmware core, on a simulated clock: never a pulse unless armed, an open
//! interlock stops the output and disarms, rate and duty limits hold across bursts, the watchdog
//! disarms a silent host, and each refusal carries its error code. A proptest drives random
//! request sequences (in and far out of limits) with interlock changes and checks the emitted
//! pulse train against the limits.

mod common;

use common::{Pulse, rig};
use proptest::prelude::*;
use tprf_firmware_core::DEFAULT_LIMITS as L;
use tprf_firmware_core::outbox::Reply;
use tprf_protocol::{ErrorCode, PulseConfig, Request, TriggerConfig, TriggerMode};

const MS: u64 = 1_000_000;

fn ok_pulse() -> PulseConfig {
    // 10 ns every 100 us: 0.01 % duty, 10 kHz.
    PulseConfig {
        width_ns: 10,
        period_ns: 100_000,
        count: 5,
    }
}

fn refused(code: ErrorCode) -> impl Fn(Reply) {
    move |r| match r {
        Reply::Refused { code: c, .. } => assert_eq!(c, code),
        other => panic!("expected refusal {code:?}, got {other:?}"),
    }
}

fn acked(r: Reply) {
    assert!(matches!(r, Reply::Ack { .. }), "expected ack, got {r:?}");
}

#[test]
fn fire_needs_arming_and_arming_needs_a_closed_interlock() {
    let mut r = rig();
    acked(r.fw.handle(Request::SetPulse(ok_pulse()), 0));
    refused(ErrorCode::NotArmed)(r.fw.handle(Request::Fire, MS));
    r.interlock.set(false);
    refused(ErrorCode::InterlockOpen)(r.fw.handle(Request::Arm, 2 * MS));
    r.interlock.set(true);
    acked(r.fw.handle(Request::Arm, 3 * MS));
    acked(r.fw.handle(Request::Fire, 4 * MS));
    let pulses = r.pulser.pulses();
    assert_eq!(pulses.len(), 5);
    assert_eq!(
        pulses[0],
        Pulse {
            at: 4 * MS,
            width: 10
        }
    );
    assert_eq!(pulses[4].at, 4 * MS + 4 * 100_000);
}

#[test]
fn arming_without_pulse_config_then_fire_is_refused() {
    let mut r = rig();
    acked(r.fw.handle(Request::Arm, 0));
    refused(ErrorCode::NoPulseConfigured)(r.fw.handle(Request::Fire, 1));
    assert!(r.pulser.pulses().is_empty());
}

#[test]
fn out_of_limit_pulses_are_refused_with_their_code() {
    let mut r = rig();
    let cases = [
        (
            PulseConfig {
                width_ns: 2_000,
                period_ns: 10_000_000,
                count: 1,
            },
            ErrorCode::PulseWidthOutOfRange,
        ),
        (
            PulseConfig {
                width_ns: 4,
                period_ns: 100_000,
                count: 1,
            },
            ErrorCode::PulseWidthOutOfRange,
        ),
        (
            PulseConfig {
                width_ns: 10,
                period_ns: 100_000,
                count: 0,
            },
            ErrorCode::PulseCountOutOfRange,
        ),
        (
            PulseConfig {
                width_ns: 10,
                period_ns: 100_000,
                count: 2_000_000,
            },
            ErrorCode::PulseCountOutOfRange,
        ),
        // 200 kHz > 100 kHz.
        (
            PulseConfig {
                width_ns: 8,
                period_ns: 5_000,
                count: 1,
            },
            ErrorCode::RateTooHigh,
        ),
        // 100 ns per 50 us = 0.2 % > 0.1 %.
        (
            PulseConfig {
                width_ns: 100,
                period_ns: 50_000,
                count: 1,
            },
            ErrorCode::DutyCycleTooHigh,
        ),
    ];
    for (p, code) in cases {
        refused(code)(r.fw.handle(Request::SetPulse(p), 0));
    }
    // At exactly the limits: 1 us per 1 ms is 0.1 %, 10 us period is 100 kHz.
    acked(r.fw.handle(
        Request::SetPulse(PulseConfig {
            width_ns: 1_000,
            period_ns: 1_000_000,
            count: 1,
        }),
        0,
    ));
    acked(r.fw.handle(
        Request::SetPulse(PulseConfig {
            width_ns: 10,
            period_ns: 10_000,
            count: 1,
        }),
        0,
    ));
    assert_eq!(r.fw.status().last_error, Some(ErrorCode::DutyCycleTooHigh));
}

#[test]
fn interlock_opening_mid_burst_stops_it_and_disarms() {
    let mut r = rig();
    let p = PulseConfig {
        width_ns: 10,
        period_ns: 100_000,
        count: 1000,
    };
    acked(r.fw.handle(Request::SetPulse(p), 0));
    acked(r.fw.handle(Request::Arm, 0));
    acked(r.fw.handle(Request::Fire, MS));
    r.fw.poll(MS + 250_000);
    r.interlock.set(false);
    r.fw.poll(MS + 350_000);
    assert!(!r.fw.is_armed());
    let s = r.fw.status();
    assert!(!s.firing && !s.interlock_closed);
    assert_eq!(s.last_error, Some(ErrorCode::InterlockOpen));
    // Pulses at +0, +100, +200, +300 us started before the stop at +350 us; none after.
    assert_eq!(r.pulser.pulses().len(), 4);
    assert_eq!(s.pulses_fired, 4);
    // Closing it again does not re-arm.
    r.interlock.set(true);
    r.fw.poll(2 * MS);
    refused(ErrorCode::NotArmed)(r.fw.handle(Request::Fire, 2 * MS));
}

#[test]
fn repeated_fire_cannot_beat_the_rate_limit() {
    let mut r = rig();
    let p = PulseConfig {
        width_ns: 10,
        period_ns: 10_000,
        count: 1,
    };
    acked(r.fw.handle(Request::SetPulse(p), 0));
    acked(r.fw.handle(Request::Arm, 0));
    acked(r.fw.handle(Request::Fire, 0));
    // 5 us after the pulse: a second one would be a 200 kHz rate.
    refused(ErrorCode::RateTooHigh)(r.fw.handle(Request::Fire, 5_000));
    acked(r.fw.handle(Request::Fire, 10_000));
    assert_eq!(r.pulser.pulses().len(), 2);
}

#[test]
fn repeated_fire_cannot_beat_the_duty_limit() {
    let mut r = rig();
    // 1 us pulses need 1 ms between them for 0.1 %.
    acked(r.fw.handle(
        Request::SetPulse(PulseConfig {
            width_ns: 1_000,
            period_ns: 1_000_000,
            count: 1,
        }),
        0,
    ));
    acked(r.fw.handle(Request::Arm, 0));
    acked(r.fw.handle(Request::Fire, 0));
    refused(ErrorCode::DutyCycleTooHigh)(r.fw.handle(Request::Fire, 500_000));
    acked(r.fw.handle(Request::Fire, 1_000_000));
}

#[test]
fn a_burst_in_progress_is_busy_and_disarm_stops_it() {
    let mut r = rig();
    let p = PulseConfig {
        width_ns: 10,
        period_ns: 100_000,
        count: 100,
    };
    acked(r.fw.handle(Request::SetPulse(p), 0));
    acked(r.fw.handle(Request::Arm, 0));
    acked(r.fw.handle(Request::Fire, 0));
    refused(ErrorCode::Busy)(r.fw.handle(Request::Fire, 1_000_000));
    refused(ErrorCode::Busy)(r.fw.handle(Request::SetPulse(ok_pulse()), 1_000_000));
    acked(r.fw.handle(Request::Disarm, 1_050_000));
    // Pulses at 0, 0.1, ..., 1.0 ms: 11 before the disarm at 1.05 ms.
    assert_eq!(r.pulser.pulses().len(), 11);
    assert_eq!(r.fw.status().pulses_fired, 11);
}

#[test]
fn a_board_holding_off_refuses_fire_as_busy() {
    let mut r = rig();
    acked(r.fw.handle(Request::SetPulse(ok_pulse()), 0));
    acked(r.fw.handle(Request::Arm, 0));
    r.pulser.set_ready(false);
    refused(ErrorCode::Busy)(r.fw.handle(Request::Fire, MS));
    assert!(r.pulser.bursts().is_empty(), "nothing was started");
    r.pulser.set_ready(true);
    acked(r.fw.handle(Request::Fire, 2 * MS));
    assert_eq!(r.pulser.bursts().len(), 1);
}

#[test]
fn watchdog_disarms_a_silent_host() {
    let mut r = rig();
    acked(r.fw.handle(Request::SetPulse(ok_pulse()), 0));
    acked(r.fw.handle(Request::Arm, 0));
    r.fw.poll(1_900 * MS);
    acked(r.fw.handle(Request::Heartbeat, 1_900 * MS));
    r.fw.poll(3_800 * MS);
    assert!(
        r.fw.is_armed(),
        "heartbeat at 1.9 s keeps it armed until 3.9 s"
    );
    r.fw.poll(3_901 * MS);
    assert!(!r.fw.is_armed());
    assert_eq!(r.fw.status().last_error, Some(ErrorCode::WatchdogExpired));
    refused(ErrorCode::NotArmed)(r.fw.handle(Request::Fire, 3_902 * MS));
}

#[test]
fn garbage_on_the_line_is_refused_and_does_not_feed_the_watchdog() {
    let mut r = rig();
    acked(r.fw.handle(Request::Arm, 0));
    for t in 1..=30u64 {
        r.fw.receive(&[0x13, 0x37, 0x42, 0x00], t * 100 * MS);
    }
    assert!(!r.fw.is_armed(), "3 s of noise, no valid request: disarmed");
    let mut out = Vec::new();
    r.fw.transmit(&mut |b: &[u8]| {
        out.extend_from_slice(b);
        b.len()
    });
    let mut reader = tprf_protocol::FrameReader::<64>::new();
    let mut codes = Vec::new();
    for b in out {
        if let Some(Ok(f)) = reader.push(b) {
            if let Ok((_, tprf_protocol::Response::Refused { code, .. })) =
                tprf_protocol::Response::decode(f)
            {
                codes.push(code);
            }
        }
    }
    // 8 reply slots: the rest of the refusals were dropped, not blocking anything.
    assert_eq!(codes, vec![ErrorCode::BadFrame; 8]);
}

#[test]
fn trigger_must_fit_the_period() {
    let mut r = rig();
    acked(r.fw.handle(Request::SetPulse(ok_pulse()), 0));
    let t = TriggerConfig {
        mode: TriggerMode::EveryPulse,
        lead_ns: 200_000,
        width_ns: 100,
        active_high: true,
    };
    refused(ErrorCode::TriggerOutOfRange)(r.fw.handle(Request::SetTrigger(t), 0));
    let t = TriggerConfig { lead_ns: 500, ..t };
    acked(r.fw.handle(Request::SetTrigger(t), 0));
    acked(r.fw.handle(Request::Arm, 0));
    acked(r.fw.handle(Request::Fire, MS));
    // The first laser pulse follows the trigger's lead.
    assert_eq!(r.pulser.pulses()[0].at, MS + 500);
}

/// One step of a random session.
#[derive(Debug, Clone)]
enum Step {
    Request(Request),
    Interlock(bool),
    Idle,
}

fn any_pulse() -> impl Strategy<Value = PulseConfig> {
    // Around the limits and far beyond them.
    (
        prop_oneof![0u32..20, 0u32..2_000, any::<u32>()],
        prop_oneof![0u32..20_000, 0u32..2_000_000, any::<u32>()],
        prop_oneof![0u32..50, any::<u32>()],
    )
        .prop_map(|(width_ns, period_ns, count)| PulseConfig {
            width_ns,
            period_ns,
            count,
        })
}

fn step() -> impl Strategy<Value = (u64, Step)> {
    let s = prop_oneof![
        3 => any_pulse().prop_map(|p| Step::Request(Request::SetPulse(p))),
        3 => Just(Step::Request(Request::Arm)),
        1 => Just(Step::Request(Request::Disarm)),
        6 => Just(Step::Request(Request::Fire)),
        1 => (0u32..300_000, 0u32..2_000).prop_map(|(lead_ns, width_ns)| Step::Request(
            Request::SetTrigger(TriggerConfig { mode: TriggerMode::EveryPulse, lead_ns, width_ns, active_high: true }))),
        1 => Just(Step::Request(Request::Heartbeat)),
        2 => any::<bool>().prop_map(Step::Interlock),
        2 => Just(Step::Idle),
    ];
    // Steps from 0 to 3 s apart (the watchdog's 2 s included), mostly short.
    (
        prop_oneof![0u64..20_000, 0u64..2_000_000, 0u64..3_000 * MS],
        s,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]
    #[test]
    fn safety_invariants_hold_for_any_session(steps in proptest::collection::vec(step(), 1..60)) {
        let mut r = rig();
        let mut now = 0u64;
        // (time, armed after the step, interlock after the step)
        let mut timeline = Vec::new();
        for (dt, s) in steps {
            now += dt;
            match s {
                Step::Interlock(closed) => {
                    r.interlock.set(closed);
                    r.fw.poll(now);
                }
                Step::Idle => r.fw.poll(now),
                Step::Request(req) => {
                    let was_armed = r.fw.is_armed();
                    let reply = r.fw.handle(req, now);
                    if req == Request::Fire && !was_armed {
                        let not_armed = matches!(reply, Reply::Refused { code: ErrorCode::NotArmed, .. });
                        prop_assert!(not_armed, "fire while disarmed answered {:?}", reply);
                    }
                }
            }
            timeline.push((now, r.fw.is_armed(), r.interlock.get()));
        }
        let pulses = r.pulser.pulses();
        for p in &pulses {
            // The state in force when the pulse started: the last step at or before it.
            let i = timeline.partition_point(|(t, _, _)| *t <= p.at);
            prop_assert!(i > 0);
            let (_, armed, closed) = timeline[i - 1];
            prop_assert!(armed, "pulse at {} while disarmed", p.at);
            prop_assert!(closed, "pulse at {} with the interlock open", p.at);
            prop_assert!(p.width >= L.min_width_ns && p.width <= L.max_width_ns);
        }
        for w in pulses.windows(2) {
            let gap = w[1].at - w[0].at;
            prop_assert!(gap * L.max_rate_hz as u64 >= 1_000_000_000, "gap {gap} ns above the rate limit");
            prop_assert!(w[0].width as u64 * 1_000_000 <= L.max_duty_ppm as u64 * gap,
                "width {} then gap {gap}: duty above the limit", w[0].width);
        }
        let fired = r.fw.status().pulses_fired;
        prop_assert!(fired <= pulses.len() as u64);
    }
}

/// The random sessions above do fire: a sanity check that the strategy reaches the pulser
/// (otherwise the invariants would hold vacuously).
#[test]
fn random_sessions_do_emit_pulses() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strategy = proptest::collection::vec(step(), 1..60);
    let mut sessions_with_pulses = 0;
    for _ in 0..200 {
        let steps = strategy.new_tree(&mut runner).unwrap().current();
        let mut r = rig();
        let mut now = 0;
        for (dt, s) in steps {
            now += dt;
            match s {
                Step::Interlock(c) => {
                    r.interlock.set(c);
                    r.fw.poll(now);
                }
                Step::Idle => r.fw.poll(now),
                Step::Request(q) => {
                    r.fw.handle(q, now);
                }
            }
        }
        if !r.pulser.pulses().is_empty() {
            sessions_with_pulses += 1;
        }
    }
    assert!(
        sessions_with_pulses >= 20,
        "only {sessions_with_pulses} of 200 sessions fired"
    );
}
