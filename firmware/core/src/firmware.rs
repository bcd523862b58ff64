//! The command handler and its state machine: requests in, replies and histogram frames out,
//! and the laser safety rules that hold whatever the host sends — never a pulse unless armed,
//! an open interlock stops the output and disarms at once, the rate and duty limits hold across
//! bursts, and a silent host gets the pulser disarmed by the watchdog.

use tprf_protocol::{
    BoardKind, Capabilities, DecodeError, ErrorCode, FrameReader, Identity, PROTOCOL_VERSION,
    PulseConfig, Request, SafetyLimits, Status, TriggerConfig, TriggerMode,
};

use crate::Instant;
use crate::hal::{Burst, Interlock, PulseOutput};
use crate::outbox::{Outbox, Reply};
use crate::queue::FrameQueue;
use crate::safety::{check_pulse, check_trigger, check_trigger_fits};
use crate::sensor::{Sensor, SensorFault};
use crate::sequencer::Sequencer;
use crate::watchdog::Watchdog;

/// Fastest histogram stream: the ams sample configurations' shortest period is 33 ms.
pub const MAX_STREAM_HZ: u16 = 30;

/// SPAD maps whose histograms are 10 channels of one 3x3 measurement: 1, 2, 3, 6, 11, 12, as
/// third-party TMF882x drivers list the 3x3 maps (the ams source consulted does not list them).
/// Time-multiplexed maps (4x4, 3x6) send two configurations per frame, which this firmware does
/// not assemble.
pub const SUPPORTED_SPAD_MAPS: [u8; 6] = [1, 2, 3, 6, 11, 12];

/// What the firmware says of itself in Identify.
#[derive(Debug, Clone, Copy)]
pub struct BoardInfo {
    pub board: BoardKind,
    pub firmware_version: [u8; 3],
    pub serial: u64,
    pub limits: SafetyLimits,
    pub sensor_id: u8,
}

const NO_TRIGGER: TriggerConfig = TriggerConfig {
    mode: TriggerMode::Off,
    lead_ns: 0,
    width_ns: 0,
    active_high: true,
};

/// Longest request frame the reader keeps (the longest request encodes to 24 bytes).
const REQUEST_FRAME_LEN: usize = 64;

pub struct Firmware<P, I, S, const Q: usize> {
    info: BoardInfo,
    pulser: P,
    interlock: I,
    sensor: S,
    armed: bool,
    pulse: Option<PulseConfig>,
    trigger: TriggerConfig,
    sequencer: Sequencer,
    watchdog: Watchdog,
    streaming: bool,
    queue: FrameQueue<Q>,
    outbox: Outbox,
    reader: FrameReader<REQUEST_FRAME_LEN>,
    last_error: Option<ErrorCode>,
    /// What the interlock read at the last poll (for Status).
    interlock_closed: bool,
    now: Instant,
}

impl<P: PulseOutput, I: Interlock, S: Sensor, const Q: usize> Firmware<P, I, S, Q> {
    pub fn new(info: BoardInfo, pulser: P, interlock: I, sensor: S) -> Self {
        Firmware {
            info,
            pulser,
            interlock,
            sensor,
            armed: false,
            pulse: None,
            trigger: NO_TRIGGER,
            sequencer: Sequencer::new(),
            watchdog: Watchdog::new(info.limits.heartbeat_timeout_ms),
            streaming: false,
            queue: FrameQueue::new(),
            outbox: Outbox::new(),
            reader: FrameReader::new(),
            last_error: None,
            interlock_closed: false,
            now: 0,
        }
    }

    pub fn pulser(&self) -> &P {
        &self.pulser
    }

    pub fn sensor_mut(&mut self) -> &mut S {
        &mut self.sensor
    }

    pub fn is_armed(&self) -> bool {
        self.armed
    }

    fn shut_down(&mut self, now: Instant, why: ErrorCode) {
        self.sequencer.stop(now, &mut self.pulser);
        self.armed = false;
        self.last_error = Some(why);
    }

    /// The safety checks that do not wait for a request; call as often as the main loop runs
    /// (and from the interlock pin's interrupt). Also services the sensor.
    pub fn poll(&mut self, now: Instant) {
        self.now = now;
        self.interlock_closed = self.interlock.is_closed();
        if !self.interlock_closed {
            if self.armed || self.sequencer.is_running() {
                self.shut_down(now, ErrorCode::InterlockOpen);
            }
        } else if self.armed && self.watchdog.expired(now) {
            self.shut_down(now, ErrorCode::WatchdogExpired);
        }
        self.sequencer.update(now);
        if self.streaming {
            let sensor_id = self.info.sensor_id;
            match self.sensor.poll() {
                Ok(Some(counts)) => {
                    self.queue.push(sensor_id, now / 1_000, counts);
                }
                Ok(None) => {}
                Err(SensorFault::FrameLost) => self.queue.lost(),
                Err(SensorFault::Bus) => self.last_error = Some(ErrorCode::SensorFault),
            }
        }
    }

    /// Feeds bytes from the host; each complete frame is decoded, handled and answered.
    /// A frame that fails to decode is answered with a refusal (tag 0) and does not feed the
    /// watchdog: line noise must not keep a pulser armed.
    pub fn receive(&mut self, bytes: &[u8], now: Instant) {
        // The safety checks run before anything from the line is looked at, so a stream of
        // noise (which never feeds the watchdog) still lets the watchdog expire.
        self.poll(now);
        for &b in bytes {
            let decoded = match self.reader.push(b) {
                None => continue,
                Some(Err(_too_long)) => Err((0, ErrorCode::BadFrame)),
                Some(Ok(frame)) => Request::decode(frame).map_err(|e| match e {
                    DecodeError::Version { .. } => (0, ErrorCode::UnsupportedVersion),
                    DecodeError::UnknownKind { kind } => (kind, ErrorCode::UnknownRequest),
                    _ => (0, ErrorCode::BadFrame),
                }),
            };
            match decoded {
                Ok((tag, request)) => {
                    let reply = self.handle(request, now);
                    self.outbox.reply(tag, reply);
                }
                Err((of, code)) => {
                    self.last_error = Some(code);
                    self.outbox.reply(0, Reply::Refused { of, code });
                }
            }
        }
    }

    /// Handles one decoded request at `now` and returns the reply.
    pub fn handle(&mut self, request: Request, now: Instant) -> Reply {
        self.poll(now);
        self.watchdog.feed(now);
        let of = request.kind();
        match self.execute(request, now) {
            Ok(reply) => reply,
            Err(code) => {
                self.last_error = Some(code);
                Reply::Refused { of, code }
            }
        }
    }

    fn execute(&mut self, request: Request, now: Instant) -> Result<Reply, ErrorCode> {
        let of = request.kind();
        let ack = Ok(Reply::Ack { of });
        match request {
            Request::Identify => Ok(Reply::Identity(self.identity())),
            Request::GetStatus => Ok(Reply::Status(self.status())),
            Request::Heartbeat => ack,
            Request::SetPulse(p) => {
                if self.sequencer.is_running() {
                    return Err(ErrorCode::Busy);
                }
                check_pulse(&p, &self.info.limits)?;
                check_trigger_fits(&self.trigger, &p)?;
                self.pulse = Some(p);
                ack
            }
            Request::SetTrigger(t) => {
                if self.sequencer.is_running() {
                    return Err(ErrorCode::Busy);
                }
                check_trigger(&t, &self.info.limits)?;
                if let Some(p) = &self.pulse {
                    check_trigger_fits(&t, p)?;
                }
                self.trigger = t;
                self.pulser.trigger_configured(&t);
                ack
            }
            Request::Arm => {
                if !self.interlock.is_closed() {
                    return Err(ErrorCode::InterlockOpen);
                }
                self.armed = true;
                ack
            }
            Request::Disarm => {
                self.sequencer.stop(now, &mut self.pulser);
                self.armed = false;
                ack
            }
            Request::Fire => {
                if !self.armed {
                    return Err(ErrorCode::NotArmed);
                }
                if !self.interlock.is_closed() {
                    self.shut_down(now, ErrorCode::InterlockOpen);
                    return Err(ErrorCode::InterlockOpen);
                }
                let pulse = self.pulse.ok_or(ErrorCode::NoPulseConfigured)?;
                // Re-checked at fire: the limits hold even if a stored configuration were stale.
                check_pulse(&pulse, &self.info.limits)?;
                let offset = match self.trigger.mode {
                    TriggerMode::Off => 0,
                    _ => self.trigger.lead_ns,
                };
                let burst = Burst {
                    pulse,
                    trigger: self.trigger,
                    first_pulse_offset_ns: offset,
                };
                self.sequencer
                    .fire(burst, now, &self.info.limits, &mut self.pulser)?;
                ack
            }
            Request::StartStream { spad_map, rate_hz } => {
                if !self.sensor.present() {
                    return Err(ErrorCode::SensorAbsent);
                }
                if rate_hz == 0 || rate_hz > MAX_STREAM_HZ {
                    return Err(ErrorCode::StreamRateOutOfRange);
                }
                if !SUPPORTED_SPAD_MAPS.contains(&spad_map) {
                    return Err(ErrorCode::UnsupportedSpadMap);
                }
                // A new configuration is written with the sensor stopped.
                if self.streaming {
                    self.sensor.stop();
                    self.streaming = false;
                }
                let period_ms = 1000u16.div_ceil(rate_hz);
                self.sensor
                    .start(spad_map, period_ms)
                    .map_err(|_| ErrorCode::SensorFault)?;
                self.streaming = true;
                ack
            }
            Request::StopStream => {
                if self.streaming {
                    self.sensor.stop();
                }
                self.streaming = false;
                ack
            }
        }
    }

    pub fn identity(&self) -> Identity {
        let mut caps = Capabilities::PULSER;
        if self.sensor.present() {
            caps |= Capabilities::SENSOR;
        }
        Identity {
            protocol_version: PROTOCOL_VERSION,
            firmware_version: self.info.firmware_version,
            board: self.info.board,
            capabilities: Capabilities(caps),
            serial: self.info.serial,
            limits: self.info.limits,
        }
    }

    pub fn status(&self) -> Status {
        Status {
            armed: self.armed,
            interlock_closed: self.interlock_closed,
            firing: self.sequencer.is_running(),
            streaming: self.streaming,
            pulses_fired: self.sequencer.pulses_fired(),
            frames_produced: self.queue.produced(),
            frames_dropped: self.queue.dropped(),
            last_error: self.last_error,
            uptime_ms: self.now / 1_000_000,
        }
    }

    /// Sends replies, then histogram frames, through `write` (returns how many bytes it took).
    pub fn transmit(&mut self, write: &mut impl FnMut(&[u8]) -> usize) -> usize {
        self.outbox.transmit(&mut self.queue, write)
    }

    pub fn queued_frames(&self) -> usize {
        self.queue.len()
    }
}
