//! USBTMC class control requests on endpoint 0: the setup packets a host sends and the
//! decoders for the device's replies (abort bulk-OUT/IN, clear, GET_CAPABILITIES,
//! READ_STATUS_BYTE), with the USBTMC status codes.
//!
//! Every request is device-to-host (the reply is data the host reads), so each is described by
//! a [`ControlRequest`] a backend can send as a control-IN transfer. Decoders are pure and take
//! any bytes: a reply that is too short or says something unknown is an error, never a panic.

use std::fmt;

/// bmRequestType: device-to-host, class request, recipient the interface.
pub const TYPE_CLASS_INTERFACE_IN: u8 = 0xA1;
/// bmRequestType: device-to-host, class request, recipient an endpoint.
pub const TYPE_CLASS_ENDPOINT_IN: u8 = 0xA2;

pub const INITIATE_ABORT_BULK_OUT: u8 = 1;
pub const CHECK_ABORT_BULK_OUT_STATUS: u8 = 2;
pub const INITIATE_ABORT_BULK_IN: u8 = 3;
pub const CHECK_ABORT_BULK_IN_STATUS: u8 = 4;
pub const INITIATE_CLEAR: u8 = 5;
pub const CHECK_CLEAR_STATUS: u8 = 6;
pub const GET_CAPABILITIES: u8 = 7;
pub const INDICATOR_PULSE: u8 = 64;
/// USB488 subclass requests.
pub const READ_STATUS_BYTE: u8 = 128;
pub const REN_CONTROL: u8 = 160;
pub const GO_TO_LOCAL: u8 = 161;
pub const LOCAL_LOCKOUT: u8 = 162;

/// Bytes in a GET_CAPABILITIES reply.
pub const CAPABILITIES_LEN: usize = 24;

/// One class request as a backend sends it: the fields of the setup packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ControlRequest {
    pub request_type: u8,
    pub request: u8,
    pub value: u16,
    pub index: u16,
    /// wLength: how many reply bytes the host accepts.
    pub length: u16,
}

impl ControlRequest {
    /// Ask the device to abort the bulk-OUT transfer with `tag` on endpoint `endpoint`.
    pub fn initiate_abort_bulk_out(tag: u8, endpoint: u8) -> Self {
        Self::endpoint(INITIATE_ABORT_BULK_OUT, tag.into(), endpoint, 2)
    }
    pub fn check_abort_bulk_out_status(endpoint: u8) -> Self {
        Self::endpoint(CHECK_ABORT_BULK_OUT_STATUS, 0, endpoint, 8)
    }
    /// Ask the device to abort the bulk-IN transfer with `tag` on endpoint `endpoint` (the
    /// endpoint address, with its 0x80 direction bit).
    pub fn initiate_abort_bulk_in(tag: u8, endpoint: u8) -> Self {
        Self::endpoint(INITIATE_ABORT_BULK_IN, tag.into(), endpoint, 2)
    }
    pub fn check_abort_bulk_in_status(endpoint: u8) -> Self {
        Self::endpoint(CHECK_ABORT_BULK_IN_STATUS, 0, endpoint, 8)
    }
    /// Ask the device to clear its input and output buffers (the bulk equivalent of GPIB
    /// device clear).
    pub fn initiate_clear(interface: u8) -> Self {
        Self::interface(INITIATE_CLEAR, 0, interface, 1)
    }
    pub fn check_clear_status(interface: u8) -> Self {
        Self::interface(CHECK_CLEAR_STATUS, 0, interface, 2)
    }
    pub fn get_capabilities(interface: u8) -> Self {
        Self::interface(GET_CAPABILITIES, 0, interface, CAPABILITIES_LEN as u16)
    }
    /// USB488 READ_STATUS_BYTE; `tag` is from its own sequence, 2..=127.
    pub fn read_status_byte(tag: u8, interface: u8) -> Self {
        Self::interface(READ_STATUS_BYTE, tag.into(), interface, 3)
    }

    fn endpoint(request: u8, value: u16, endpoint: u8, length: u16) -> Self {
        ControlRequest {
            request_type: TYPE_CLASS_ENDPOINT_IN,
            request,
            value,
            index: endpoint.into(),
            length,
        }
    }
    fn interface(request: u8, value: u16, interface: u8, length: u16) -> Self {
        ControlRequest {
            request_type: TYPE_CLASS_INTERFACE_IN,
            request,
            value,
            index: interface.into(),
            length,
        }
    }
}

/// USBTMC_status values (USBTMC 1.0 table 16, USB488 table 10).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Success,
    Pending,
    /// USB488: READ_STATUS_BYTE while the interrupt-IN endpoint is still busy.
    InterruptInBusy,
    Failed,
    TransferNotInProgress,
    SplitNotInProgress,
    SplitInProgress,
    Unknown(u8),
}

impl Status {
    pub fn from_code(code: u8) -> Status {
        match code {
            0x01 => Status::Success,
            0x02 => Status::Pending,
            0x20 => Status::InterruptInBusy,
            0x80 => Status::Failed,
            0x81 => Status::TransferNotInProgress,
            0x82 => Status::SplitNotInProgress,
            0x83 => Status::SplitInProgress,
            other => Status::Unknown(other),
        }
    }

    pub fn code(self) -> u8 {
        match self {
            Status::Success => 0x01,
            Status::Pending => 0x02,
            Status::InterruptInBusy => 0x20,
            Status::Failed => 0x80,
            Status::TransferNotInProgress => 0x81,
            Status::SplitNotInProgress => 0x82,
            Status::SplitInProgress => 0x83,
            Status::Unknown(code) => code,
        }
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self {
            Status::Success => "STATUS_SUCCESS",
            Status::Pending => "STATUS_PENDING",
            Status::InterruptInBusy => "STATUS_INTERRUPT_IN_BUSY",
            Status::Failed => "STATUS_FAILED",
            Status::TransferNotInProgress => "STATUS_TRANSFER_NOT_IN_PROGRESS",
            Status::SplitNotInProgress => "STATUS_SPLIT_NOT_IN_PROGRESS",
            Status::SplitInProgress => "STATUS_SPLIT_IN_PROGRESS",
            Status::Unknown(_) => "an unknown status",
        };
        write!(f, "{name} (0x{:02X})", self.code())
    }
}

/// A control reply that cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ControlError {
    #[error("USBTMC {request} reply cut short: {got} of {needed} bytes")]
    Short {
        request: &'static str,
        got: usize,
        needed: usize,
    },
}

fn need(request: &'static str, bytes: &[u8], needed: usize) -> Result<(), ControlError> {
    if bytes.len() < needed {
        Err(ControlError::Short {
            request,
            got: bytes.len(),
            needed,
        })
    } else {
        Ok(())
    }
}

/// The reply to INITIATE_ABORT_BULK_OUT/IN: a status and the bTag the device was working on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InitiateAbortReply {
    pub status: Status,
    pub tag: u8,
}

pub fn decode_initiate_abort(bytes: &[u8]) -> Result<InitiateAbortReply, ControlError> {
    need("INITIATE_ABORT", bytes, 2)?;
    Ok(InitiateAbortReply {
        status: Status::from_code(bytes[0]),
        tag: bytes[1],
    })
}

/// The reply to CHECK_ABORT_BULK_OUT_STATUS / CHECK_ABORT_BULK_IN_STATUS.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CheckAbortReply {
    pub status: Status,
    /// Bulk-IN only: the device still has queued data the host must read before the abort
    /// can finish (bmAbortBulkIn bit 0).
    pub bulk_in_has_data: bool,
    /// Bytes the device received (OUT) or sent (IN) of the aborted transfer.
    pub bytes_transferred: u32,
}

pub fn decode_check_abort(bytes: &[u8]) -> Result<CheckAbortReply, ControlError> {
    need("CHECK_ABORT_STATUS", bytes, 8)?;
    Ok(CheckAbortReply {
        status: Status::from_code(bytes[0]),
        bulk_in_has_data: bytes[1] & 0x01 != 0,
        bytes_transferred: u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]),
    })
}

pub fn decode_initiate_clear(bytes: &[u8]) -> Result<Status, ControlError> {
    need("INITIATE_CLEAR", bytes, 1)?;
    Ok(Status::from_code(bytes[0]))
}

/// The reply to CHECK_CLEAR_STATUS.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CheckClearReply {
    pub status: Status,
    /// The device wants the host to read (and discard) bulk-IN before the clear finishes.
    pub bulk_in_has_data: bool,
}

pub fn decode_check_clear(bytes: &[u8]) -> Result<CheckClearReply, ControlError> {
    need("CHECK_CLEAR_STATUS", bytes, 2)?;
    Ok(CheckClearReply {
        status: Status::from_code(bytes[0]),
        bulk_in_has_data: bytes[1] & 0x01 != 0,
    })
}

/// What the device says it can do (GET_CAPABILITIES, USBTMC table 37 and USB488 table 8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Capabilities {
    pub status_code: u8,
    /// bcdUSBTMC, e.g. 0x0100 for 1.00.
    pub usbtmc_version: u16,
    pub indicator_pulse: bool,
    pub talk_only: bool,
    pub listen_only: bool,
    /// The device can end a bulk-IN transfer at a TermChar.
    pub term_char: bool,
    /// bcdUSB488 (0 for a plain USBTMC device).
    pub usb488_version: u16,
    /// USB488.2 interface (as opposed to plain USB488).
    pub usb4882: bool,
    /// Accepts REN_CONTROL, GO_TO_LOCAL and LOCAL_LOCKOUT.
    pub remote_local: bool,
    /// Accepts the TRIGGER bulk message.
    pub trigger: bool,
    /// Understands SCPI.
    pub scpi: bool,
    /// SR1: service request capable (status byte on interrupt-IN).
    pub service_request: bool,
    /// RL1: full remote/local.
    pub remote_local_full: bool,
    /// DT1: device trigger.
    pub device_trigger: bool,
}

impl Capabilities {
    pub fn status(&self) -> Status {
        Status::from_code(self.status_code)
    }

    /// Encode as a device would send it; the emulated device uses this, and the round trip
    /// pins the bit positions in tests.
    pub fn encode(&self) -> [u8; CAPABILITIES_LEN] {
        let mut bytes = [0u8; CAPABILITIES_LEN];
        bytes[0] = self.status_code;
        bytes[2..4].copy_from_slice(&self.usbtmc_version.to_le_bytes());
        bytes[4] = u8::from(self.indicator_pulse) << 2
            | u8::from(self.talk_only) << 1
            | u8::from(self.listen_only);
        bytes[5] = u8::from(self.term_char);
        bytes[12..14].copy_from_slice(&self.usb488_version.to_le_bytes());
        bytes[14] =
            u8::from(self.usb4882) << 2 | u8::from(self.remote_local) << 1 | u8::from(self.trigger);
        bytes[15] = u8::from(self.scpi) << 3
            | u8::from(self.service_request) << 2
            | u8::from(self.remote_local_full) << 1
            | u8::from(self.device_trigger);
        bytes
    }
}

/// Decode a GET_CAPABILITIES reply. Reserved bits are ignored; a reply shorter than 24 bytes
/// is refused (a plain USBTMC device still sends all 24, with the USB488 part zero).
pub fn decode_capabilities(bytes: &[u8]) -> Result<Capabilities, ControlError> {
    need("GET_CAPABILITIES", bytes, CAPABILITIES_LEN)?;
    Ok(Capabilities {
        status_code: bytes[0],
        usbtmc_version: u16::from_le_bytes([bytes[2], bytes[3]]),
        indicator_pulse: bytes[4] & 0x04 != 0,
        talk_only: bytes[4] & 0x02 != 0,
        listen_only: bytes[4] & 0x01 != 0,
        term_char: bytes[5] & 0x01 != 0,
        usb488_version: u16::from_le_bytes([bytes[12], bytes[13]]),
        usb4882: bytes[14] & 0x04 != 0,
        remote_local: bytes[14] & 0x02 != 0,
        trigger: bytes[14] & 0x01 != 0,
        scpi: bytes[15] & 0x08 != 0,
        service_request: bytes[15] & 0x04 != 0,
        remote_local_full: bytes[15] & 0x02 != 0,
        device_trigger: bytes[15] & 0x01 != 0,
    })
}

/// The reply to READ_STATUS_BYTE. With an interrupt-IN endpoint the status byte arrives there
/// instead and `status_byte` here is the reserved zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StatusByteReply {
    pub status: Status,
    pub tag: u8,
    pub status_byte: u8,
}

pub fn decode_status_byte(bytes: &[u8]) -> Result<StatusByteReply, ControlError> {
    need("READ_STATUS_BYTE", bytes, 3)?;
    Ok(StatusByteReply {
        status: Status::from_code(bytes[0]),
        tag: bytes[1],
        status_byte: bytes[2],
    })
}

/// READ_STATUS_BYTE's own tag sequence: 2..=127, wrapping to 2.
#[derive(Debug, Clone, Default)]
pub struct StatusTagSequence {
    last: u8,
}

impl StatusTagSequence {
    pub fn next_tag(&mut self) -> u8 {
        self.last = if (2..127).contains(&self.last) {
            self.last + 1
        } else {
            2
        };
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn setup_packets() {
        assert_eq!(
            ControlRequest::initiate_abort_bulk_in(0x11, 0x82),
            ControlRequest {
                request_type: 0xA2,
                request: 3,
                value: 0x11,
                index: 0x82,
                length: 2
            }
        );
        assert_eq!(
            ControlRequest::check_abort_bulk_out_status(0x01),
            ControlRequest {
                request_type: 0xA2,
                request: 2,
                value: 0,
                index: 1,
                length: 8
            }
        );
        assert_eq!(
            ControlRequest::initiate_clear(0),
            ControlRequest {
                request_type: 0xA1,
                request: 5,
                value: 0,
                index: 0,
                length: 1
            }
        );
        assert_eq!(ControlRequest::check_clear_status(2).length, 2);
        assert_eq!(ControlRequest::get_capabilities(0).length, 24);
        assert_eq!(ControlRequest::get_capabilities(0).request, 7);
        assert_eq!(
            ControlRequest::read_status_byte(5, 1),
            ControlRequest {
                request_type: 0xA1,
                request: 128,
                value: 5,
                index: 1,
                length: 3
            }
        );
    }

    #[test]
    fn capabilities_of_a_usb488_scpi_scope() {
        // As a Rigol DS1000Z answers: USBTMC 1.00, USB488 1.00, 488.2 with REN/GTL/LLO and
        // TRIGGER, SCPI, SR1, RL1, DT1; no TermChar.
        let mut reply = [0u8; 24];
        reply[0] = 0x01;
        reply[2] = 0x00;
        reply[3] = 0x01;
        reply[12] = 0x00;
        reply[13] = 0x01;
        reply[14] = 0x07;
        reply[15] = 0x0F;
        let caps = decode_capabilities(&reply).unwrap();
        assert_eq!(caps.status(), Status::Success);
        assert_eq!(caps.usbtmc_version, 0x0100);
        assert_eq!(caps.usb488_version, 0x0100);
        assert!(!caps.term_char && !caps.talk_only && !caps.listen_only);
        assert!(caps.usb4882 && caps.remote_local && caps.trigger);
        assert!(caps.scpi && caps.service_request && caps.remote_local_full && caps.device_trigger);
        assert_eq!(caps.encode(), reply);
        // Each bit lands in its own field.
        let mut term = [0u8; 24];
        term[5] = 0x01;
        term[4] = 0x04;
        let caps = decode_capabilities(&term).unwrap();
        assert!(caps.term_char && caps.indicator_pulse && !caps.scpi);
        assert_eq!(
            decode_capabilities(&reply[..23]),
            Err(ControlError::Short {
                request: "GET_CAPABILITIES",
                got: 23,
                needed: 24
            })
        );
    }

    #[test]
    fn abort_clear_and_status_replies() {
        assert_eq!(
            decode_initiate_abort(&[0x81, 7]).unwrap(),
            InitiateAbortReply {
                status: Status::TransferNotInProgress,
                tag: 7
            }
        );
        let check = decode_check_abort(&[0x02, 0x01, 0, 0, 0x10, 0x27, 0, 0]).unwrap();
        assert_eq!(check.status, Status::Pending);
        assert!(check.bulk_in_has_data);
        assert_eq!(check.bytes_transferred, 10_000);
        assert_eq!(decode_initiate_clear(&[0x80]).unwrap(), Status::Failed);
        assert!(decode_check_clear(&[0x02, 0x01]).unwrap().bulk_in_has_data);
        assert_eq!(
            decode_status_byte(&[0x01, 3, 0x40]).unwrap(),
            StatusByteReply {
                status: Status::Success,
                tag: 3,
                status_byte: 0x40
            }
        );
        assert!(decode_initiate_abort(&[1]).is_err());
        assert!(decode_check_abort(&[1; 7]).is_err());
        assert!(decode_initiate_clear(&[]).is_err());
        assert!(decode_check_clear(&[1]).is_err());
        assert!(decode_status_byte(&[1, 2]).is_err());
        assert_eq!(Status::from_code(0x55), Status::Unknown(0x55));
        assert_eq!(Status::Failed.to_string(), "STATUS_FAILED (0x80)");
    }

    #[test]
    fn status_tags_run_2_to_127() {
        let mut tags = StatusTagSequence::default();
        let all: Vec<u8> = (0..126).map(|_| tags.next_tag()).collect();
        assert_eq!(all, (2..=127).collect::<Vec<u8>>());
        assert_eq!(tags.next_tag(), 2);
    }

    proptest! {
        #[test]
        fn decoders_take_any_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..32)) {
            if let Ok(caps) = decode_capabilities(&bytes) {
                // Re-encoding keeps every bit the decoder understood.
                prop_assert_eq!(decode_capabilities(&caps.encode()), Ok(caps));
            } else {
                prop_assert!(bytes.len() < CAPABILITIES_LEN);
            }
            let _ = decode_initiate_abort(&bytes);
            let _ = decode_check_abort(&bytes);
            let _ = decode_initiate_clear(&bytes);
            let _ = decode_check_clear(&bytes);
            let _ = decode_status_byte(&bytes);
        }
    }
}
