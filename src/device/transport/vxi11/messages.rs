//! The VXI-11 messages (VXIbus TCP/IP Instrument Protocol Specification, VXI-11, rev. 1.0):
//! the DEVICE_CORE program's arguments and results for create_link, device_write,
//! device_read, device_readstb, device_clear (and the other generic calls), device_lock,
//! destroy_link, and the DEVICE_ASYNC program's device_abort; the flag and reason bits and the
//! error codes. Pure XDR both ways, so the client and the mock's server share it.
//!
//! Every `unsigned short` and `char` in the specification's RPCL travels as a 32-bit XDR
//! integer, as XDR has no narrower type.

use super::xdr::{XdrError, XdrReader, XdrWriter};

pub const DEVICE_CORE_PROGRAM: u32 = 0x0607AF;
pub const DEVICE_CORE_VERSION: u32 = 1;
pub const DEVICE_ASYNC_PROGRAM: u32 = 0x0607B0;
pub const DEVICE_ASYNC_VERSION: u32 = 1;

/// DEVICE_CORE procedure numbers.
pub const CREATE_LINK: u32 = 10;
pub const DEVICE_WRITE: u32 = 11;
pub const DEVICE_READ: u32 = 12;
pub const DEVICE_READSTB: u32 = 13;
pub const DEVICE_TRIGGER: u32 = 14;
pub const DEVICE_CLEAR: u32 = 15;
pub const DEVICE_REMOTE: u32 = 16;
pub const DEVICE_LOCAL: u32 = 17;
pub const DEVICE_LOCK: u32 = 18;
pub const DEVICE_UNLOCK: u32 = 19;
pub const DESTROY_LINK: u32 = 23;
/// DEVICE_ASYNC's one procedure.
pub const DEVICE_ABORT: u32 = 1;

/// Device_Flags: wait for a lock held by another link (up to lock_timeout).
pub const FLAG_WAIT_LOCK: i32 = 1;
/// Device_Flags on device_write: this data ends the message (END).
pub const FLAG_END: i32 = 8;
/// Device_Flags on device_read: stop at termChar.
pub const FLAG_TERM_CHAR_SET: i32 = 128;

/// Device_ReadResp reason bits: requestSize bytes were returned.
pub const REASON_REQUEST_COUNT: i32 = 1;
/// The termination character was read.
pub const REASON_TERM_CHAR: i32 = 2;
/// The message ended (the instrument sent END).
pub const REASON_END: i32 = 4;

/// The longest device name a server reads in create_link: instrument names are a few bytes
/// (`inst0`, `gpib0,5`); the specification sets no limit, this is ours.
pub const MAX_DEVICE_NAME: usize = 256;

/// Device_ErrorCode values the specification defines.
pub mod error {
    pub const NO_ERROR: i32 = 0;
    pub const SYNTAX_ERROR: i32 = 1;
    pub const DEVICE_NOT_ACCESSIBLE: i32 = 3;
    pub const INVALID_LINK: i32 = 4;
    pub const PARAMETER_ERROR: i32 = 5;
    pub const CHANNEL_NOT_ESTABLISHED: i32 = 6;
    pub const OPERATION_NOT_SUPPORTED: i32 = 8;
    pub const OUT_OF_RESOURCES: i32 = 9;
    pub const DEVICE_LOCKED: i32 = 11;
    pub const NO_LOCK_HELD: i32 = 12;
    pub const IO_TIMEOUT: i32 = 15;
    pub const IO_ERROR: i32 = 17;
    pub const INVALID_ADDRESS: i32 = 21;
    pub const ABORT: i32 = 23;
    pub const CHANNEL_ALREADY_ESTABLISHED: i32 = 29;
}

/// What a Device_ErrorCode means, for messages.
pub fn describe_error(code: i32) -> &'static str {
    match code {
        error::NO_ERROR => "no error",
        error::SYNTAX_ERROR => "syntax error",
        error::DEVICE_NOT_ACCESSIBLE => "device not accessible",
        error::INVALID_LINK => "invalid link identifier",
        error::PARAMETER_ERROR => "parameter error",
        error::CHANNEL_NOT_ESTABLISHED => "channel not established",
        error::OPERATION_NOT_SUPPORTED => "operation not supported",
        error::OUT_OF_RESOURCES => "out of resources",
        error::DEVICE_LOCKED => "device locked by another link",
        error::NO_LOCK_HELD => "no lock held by this link",
        error::IO_TIMEOUT => "I/O timeout",
        error::IO_ERROR => "I/O error",
        error::INVALID_ADDRESS => "invalid address",
        error::ABORT => "abort",
        error::CHANNEL_ALREADY_ESTABLISHED => "channel already established",
        _ => "an error code the VXI-11 specification does not define",
    }
}

/// Create_LinkParms.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CreateLink {
    pub client_id: i32,
    pub lock_device: bool,
    pub lock_timeout_ms: u32,
    pub device: String,
}

impl CreateLink {
    pub fn encode(&self) -> Vec<u8> {
        XdrWriter::new()
            .i32(self.client_id)
            .bool(self.lock_device)
            .u32(self.lock_timeout_ms)
            .opaque(self.device.as_bytes())
            .finish()
    }

    pub fn decode(args: &[u8]) -> Result<CreateLink, XdrError> {
        let mut r = XdrReader::new(args);
        Ok(CreateLink {
            client_id: r.i32("clientId")?,
            lock_device: r.bool("lockDevice")?,
            lock_timeout_ms: r.u32("lock_timeout")?,
            device: String::from_utf8_lossy(r.opaque("device", MAX_DEVICE_NAME)?).into_owned(),
        })
    }
}

/// Create_LinkResp.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CreateLinkResponse {
    pub error: i32,
    pub link: i32,
    pub abort_port: u16,
    pub max_receive_size: u32,
}

impl CreateLinkResponse {
    pub fn encode(&self) -> Vec<u8> {
        XdrWriter::new()
            .i32(self.error)
            .i32(self.link)
            .u32(u32::from(self.abort_port))
            .u32(self.max_receive_size)
            .finish()
    }

    pub fn decode(results: &[u8]) -> Result<CreateLinkResponse, XdrError> {
        let mut r = XdrReader::new(results);
        Ok(CreateLinkResponse {
            error: r.i32("error")?,
            link: r.i32("lid")?,
            // An unsigned short in a 32-bit word: the high half is not a port.
            abort_port: r.u32("abortPort")? as u16,
            max_receive_size: r.u32("maxRecvSize")?,
        })
    }
}

/// Device_WriteParms.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DeviceWrite<'a> {
    pub link: i32,
    pub io_timeout_ms: u32,
    pub lock_timeout_ms: u32,
    pub flags: i32,
    pub data: &'a [u8],
}

impl<'a> DeviceWrite<'a> {
    pub fn encode(&self) -> Vec<u8> {
        XdrWriter::new()
            .i32(self.link)
            .u32(self.io_timeout_ms)
            .u32(self.lock_timeout_ms)
            .i32(self.flags)
            .opaque(self.data)
            .finish()
    }

    /// `max_data` is the server's maxRecvSize: a client must not send more in one call.
    pub fn decode(args: &'a [u8], max_data: usize) -> Result<DeviceWrite<'a>, XdrError> {
        let mut r = XdrReader::new(args);
        Ok(DeviceWrite {
            link: r.i32("lid")?,
            io_timeout_ms: r.u32("io_timeout")?,
            lock_timeout_ms: r.u32("lock_timeout")?,
            flags: r.i32("flags")?,
            data: r.opaque("data", max_data)?,
        })
    }
}

/// Device_WriteResp.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DeviceWriteResponse {
    pub error: i32,
    pub size: u32,
}

impl DeviceWriteResponse {
    pub fn encode(&self) -> Vec<u8> {
        XdrWriter::new().i32(self.error).u32(self.size).finish()
    }

    pub fn decode(results: &[u8]) -> Result<DeviceWriteResponse, XdrError> {
        let mut r = XdrReader::new(results);
        Ok(DeviceWriteResponse {
            error: r.i32("error")?,
            size: r.u32("size")?,
        })
    }
}

/// Device_ReadParms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DeviceRead {
    pub link: i32,
    pub request_size: u32,
    pub io_timeout_ms: u32,
    pub lock_timeout_ms: u32,
    pub flags: i32,
    pub term_char: u8,
}

impl DeviceRead {
    pub fn encode(&self) -> Vec<u8> {
        XdrWriter::new()
            .i32(self.link)
            .u32(self.request_size)
            .u32(self.io_timeout_ms)
            .u32(self.lock_timeout_ms)
            .i32(self.flags)
            .u32(u32::from(self.term_char))
            .finish()
    }

    pub fn decode(args: &[u8]) -> Result<DeviceRead, XdrError> {
        let mut r = XdrReader::new(args);
        Ok(DeviceRead {
            link: r.i32("lid")?,
            request_size: r.u32("requestSize")?,
            io_timeout_ms: r.u32("io_timeout")?,
            lock_timeout_ms: r.u32("lock_timeout")?,
            flags: r.i32("flags")?,
            // A char in a 32-bit word: only the low byte is the character.
            term_char: r.u32("termChar")? as u8,
        })
    }
}

/// Device_ReadResp.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DeviceReadResponse<'a> {
    pub error: i32,
    pub reason: i32,
    pub data: &'a [u8],
}

impl<'a> DeviceReadResponse<'a> {
    pub fn encode(&self) -> Vec<u8> {
        XdrWriter::new()
            .i32(self.error)
            .i32(self.reason)
            .opaque(self.data)
            .finish()
    }

    /// `max_data` is what the client asked for (requestSize): a server must not send more.
    pub fn decode(results: &'a [u8], max_data: usize) -> Result<DeviceReadResponse<'a>, XdrError> {
        let mut r = XdrReader::new(results);
        Ok(DeviceReadResponse {
            error: r.i32("error")?,
            reason: r.i32("reason")?,
            data: r.opaque("data", max_data)?,
        })
    }
}

/// Device_GenericParms: device_readstb, device_trigger, device_clear, device_remote and
/// device_local take these.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Generic {
    pub link: i32,
    pub flags: i32,
    pub lock_timeout_ms: u32,
    pub io_timeout_ms: u32,
}

impl Generic {
    pub fn encode(&self) -> Vec<u8> {
        XdrWriter::new()
            .i32(self.link)
            .i32(self.flags)
            .u32(self.lock_timeout_ms)
            .u32(self.io_timeout_ms)
            .finish()
    }

    pub fn decode(args: &[u8]) -> Result<Generic, XdrError> {
        let mut r = XdrReader::new(args);
        Ok(Generic {
            link: r.i32("lid")?,
            flags: r.i32("flags")?,
            lock_timeout_ms: r.u32("lock_timeout")?,
            io_timeout_ms: r.u32("io_timeout")?,
        })
    }
}

/// Device_LockParms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Lock {
    pub link: i32,
    pub flags: i32,
    pub lock_timeout_ms: u32,
}

impl Lock {
    pub fn encode(&self) -> Vec<u8> {
        XdrWriter::new()
            .i32(self.link)
            .i32(self.flags)
            .u32(self.lock_timeout_ms)
            .finish()
    }

    pub fn decode(args: &[u8]) -> Result<Lock, XdrError> {
        let mut r = XdrReader::new(args);
        Ok(Lock {
            link: r.i32("lid")?,
            flags: r.i32("flags")?,
            lock_timeout_ms: r.u32("lock_timeout")?,
        })
    }
}

/// Device_ReadStbResp.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadStbResponse {
    pub error: i32,
    pub status_byte: u8,
}

impl ReadStbResponse {
    pub fn encode(&self) -> Vec<u8> {
        XdrWriter::new()
            .i32(self.error)
            .u32(u32::from(self.status_byte))
            .finish()
    }

    pub fn decode(results: &[u8]) -> Result<ReadStbResponse, XdrError> {
        let mut r = XdrReader::new(results);
        Ok(ReadStbResponse {
            error: r.i32("error")?,
            status_byte: r.u32("stb")? as u8,
        })
    }
}

/// A Device_Link argument alone (destroy_link, device_unlock, device_abort).
pub fn encode_link(link: i32) -> Vec<u8> {
    XdrWriter::new().i32(link).finish()
}

pub fn decode_link(args: &[u8]) -> Result<i32, XdrError> {
    XdrReader::new(args).i32("lid")
}

/// A Device_Error result alone (most procedures answer only this).
pub fn encode_error(code: i32) -> Vec<u8> {
    XdrWriter::new().i32(code).finish()
}

pub fn decode_error(results: &[u8]) -> Result<i32, XdrError> {
    XdrReader::new(results).i32("error")
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn core_messages_round_trip(
            a in any::<i32>(), b in any::<u32>(), c in any::<u32>(), d in any::<i32>(),
            e in any::<u16>(), ch in any::<u8>(), flag in any::<bool>(),
            data in proptest::collection::vec(any::<u8>(), 0..64),
            name in "[a-z0-9,]{0,20}",
        ) {
            let link = CreateLink { client_id: a, lock_device: flag, lock_timeout_ms: b, device: name };
            prop_assert_eq!(CreateLink::decode(&link.encode()), Ok(link));
            let resp = CreateLinkResponse { error: d, link: a, abort_port: e, max_receive_size: c };
            prop_assert_eq!(CreateLinkResponse::decode(&resp.encode()), Ok(resp));
            let write = DeviceWrite { link: a, io_timeout_ms: b, lock_timeout_ms: c, flags: d, data: &data };
            let bytes = write.encode();
            prop_assert_eq!(DeviceWrite::decode(&bytes, 64), Ok(write));
            let wresp = DeviceWriteResponse { error: d, size: b };
            prop_assert_eq!(DeviceWriteResponse::decode(&wresp.encode()), Ok(wresp));
            let read = DeviceRead { link: a, request_size: b, io_timeout_ms: c, lock_timeout_ms: b, flags: d, term_char: ch };
            prop_assert_eq!(DeviceRead::decode(&read.encode()), Ok(read));
            let rresp = DeviceReadResponse { error: d, reason: a, data: &data };
            let bytes = rresp.encode();
            prop_assert_eq!(DeviceReadResponse::decode(&bytes, 64), Ok(rresp));
            let generic = Generic { link: a, flags: d, lock_timeout_ms: b, io_timeout_ms: c };
            prop_assert_eq!(Generic::decode(&generic.encode()), Ok(generic));
            let lock = Lock { link: a, flags: d, lock_timeout_ms: b };
            prop_assert_eq!(Lock::decode(&lock.encode()), Ok(lock));
            let stb = ReadStbResponse { error: d, status_byte: ch };
            prop_assert_eq!(ReadStbResponse::decode(&stb.encode()), Ok(stb));
            prop_assert_eq!(decode_link(&encode_link(a)), Ok(a));
            prop_assert_eq!(decode_error(&encode_error(d)), Ok(d));
        }

        #[test]
        fn any_bytes_decode_or_fail_without_panic(bytes in proptest::collection::vec(any::<u8>(), 0..64)) {
            let _ = CreateLink::decode(&bytes);
            let _ = DeviceWrite::decode(&bytes, 16);
            let _ = DeviceRead::decode(&bytes);
            let _ = DeviceReadResponse::decode(&bytes, 16);
            let _ = CreateLinkResponse::decode(&bytes);
            let _ = Generic::decode(&bytes);
        }
    }

    #[test]
    fn a_read_reply_larger_than_asked_is_refused() {
        let reply = DeviceReadResponse {
            error: 0,
            reason: REASON_END,
            data: b"0123456789",
        }
        .encode();
        assert!(DeviceReadResponse::decode(&reply, 4).is_err());
        assert_eq!(
            DeviceReadResponse::decode(&reply, 10).unwrap().data,
            b"0123456789"
        );
    }
}
