//! ONC RPC version 2 (RFC 5531) as VXI-11 uses it over TCP: the record marking that frames
//! each message on the stream, and the call and reply messages, with AUTH_NONE credentials
//! (VXI-11 asks for no authentication). Pure: bytes in, values out, every length bounded.
//!
//! Record marking (RFC 5531 section 11): a record is one or more fragments, each preceded by
//! four bytes, big-endian, whose top bit says "last fragment" and whose other 31 bits give the
//! fragment's length.

use super::xdr::{XdrError, XdrReader, XdrWriter};

/// The RPC protocol version this speaks (RFC 5531: "rpcvers" must be 2).
pub const RPC_VERSION: u32 = 2;
const MSG_CALL: u32 = 0;
const MSG_REPLY: u32 = 1;
/// AUTH_NONE, the only credential flavour sent or expected.
pub const AUTH_NONE: u32 = 0;
/// RFC 5531 limits the body of an opaque_auth to 400 bytes.
const MAX_AUTH_BYTES: usize = 400;
/// The top bit of a record-marking header: this fragment ends the record.
pub const LAST_FRAGMENT: u32 = 0x8000_0000;

/// Why an RPC message could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RpcError {
    #[error(transparent)]
    Xdr(#[from] XdrError),
    #[error("message type {0}: expected a call (0)")]
    NotACall(u32),
    #[error("message type {0}: expected a reply (1)")]
    NotAReply(u32),
    #[error("reply status {0} is neither accepted (0) nor denied (1)")]
    BadReplyStatus(u32),
    #[error("accept status {0} is not one RFC 5531 defines (0 to 5)")]
    BadAcceptStatus(u32),
    #[error("reject status {0} is neither RPC_MISMATCH (0) nor AUTH_ERROR (1)")]
    BadRejectStatus(u32),
    #[error("a record of more than {limit} bytes")]
    RecordTooLong { limit: usize },
    #[error("an empty fragment that does not end its record")]
    EmptyFragment,
}

/// One record-marking header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fragment {
    pub last: bool,
    pub len: u32,
}

impl Fragment {
    pub fn decode(header: [u8; 4]) -> Fragment {
        let word = u32::from_be_bytes(header);
        Fragment {
            last: word & LAST_FRAGMENT != 0,
            len: word & !LAST_FRAGMENT,
        }
    }

    pub fn encode(self) -> [u8; 4] {
        let len = self.len & !LAST_FRAGMENT;
        let word = if self.last { len | LAST_FRAGMENT } else { len };
        word.to_be_bytes()
    }
}

/// `message` framed as one record: fragments of at most `max_fragment` bytes (at least 1,
/// at most 2^31 - 1), the last one marked.
pub fn frame_record(message: &[u8], max_fragment: usize) -> Vec<u8> {
    let max_fragment = max_fragment.clamp(1, (LAST_FRAGMENT - 1) as usize);
    let mut out = Vec::with_capacity(message.len() + 4 * (1 + message.len() / max_fragment));
    let mut chunks = message.chunks(max_fragment).peekable();
    if chunks.peek().is_none() {
        out.extend_from_slice(&Fragment { last: true, len: 0 }.encode());
    }
    while let Some(chunk) = chunks.next() {
        let header = Fragment {
            last: chunks.peek().is_none(),
            len: chunk.len() as u32,
        };
        out.extend_from_slice(&header.encode());
        out.extend_from_slice(chunk);
    }
    out
}

/// The first whole record at the start of `stream`, and how many bytes it took; `None` while
/// more bytes are needed. A record longer than `limit` is an error as soon as its headers say
/// so, before its bytes have come.
pub fn take_record(stream: &[u8], limit: usize) -> Result<Option<(Vec<u8>, usize)>, RpcError> {
    let mut record = Vec::new();
    let mut at = 0;
    loop {
        let Some(header) = stream.get(at..at + 4) else {
            return Ok(None);
        };
        let fragment = Fragment::decode([header[0], header[1], header[2], header[3]]);
        let len = fragment.len as usize;
        if record.len() + len > limit {
            return Err(RpcError::RecordTooLong { limit });
        }
        if len == 0 && !fragment.last {
            return Err(RpcError::EmptyFragment);
        }
        let Some(body) = stream.get(at + 4..at + 4 + len) else {
            return Ok(None);
        };
        record.extend_from_slice(body);
        at += 4 + len;
        if fragment.last {
            return Ok(Some((record, at)));
        }
    }
}

/// Who a call is for: transaction id, program, version, procedure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CallHeader {
    pub xid: u32,
    pub program: u32,
    pub version: u32,
    pub procedure: u32,
}

/// A call as a server reads it: the header, the RPC version the client spoke, and the
/// procedure's arguments (still XDR).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Call<'a> {
    pub header: CallHeader,
    pub rpc_version: u32,
    pub args: &'a [u8],
}

/// A call message with AUTH_NONE credentials and verifier, then `args`.
pub fn encode_call(header: CallHeader, args: &[u8]) -> Vec<u8> {
    let mut w = XdrWriter::new();
    w.u32(header.xid)
        .u32(MSG_CALL)
        .u32(RPC_VERSION)
        .u32(header.program)
        .u32(header.version)
        .u32(header.procedure)
        .u32(AUTH_NONE)
        .opaque(&[])
        .u32(AUTH_NONE)
        .opaque(&[]);
    let mut bytes = w.finish();
    bytes.extend_from_slice(args);
    bytes
}

/// Read a call; credentials of any flavour are accepted and ignored (the mock asks for none).
pub fn decode_call(message: &[u8]) -> Result<Call<'_>, RpcError> {
    let mut r = XdrReader::new(message);
    let xid = r.u32("transaction id")?;
    let kind = r.u32("message type")?;
    if kind != MSG_CALL {
        return Err(RpcError::NotACall(kind));
    }
    let rpc_version = r.u32("RPC version")?;
    let program = r.u32("program")?;
    let version = r.u32("program version")?;
    let procedure = r.u32("procedure")?;
    r.u32("credential flavour")?;
    r.opaque("credential body", MAX_AUTH_BYTES)?;
    r.u32("verifier flavour")?;
    r.opaque("verifier body", MAX_AUTH_BYTES)?;
    Ok(Call {
        header: CallHeader {
            xid,
            program,
            version,
            procedure,
        },
        rpc_version,
        args: r.remaining(),
    })
}

/// What a reply says, after its transaction id.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ReplyBody<'a> {
    /// Accepted and executed: the procedure's results (XDR).
    Success(&'a [u8]),
    ProgramUnavailable,
    ProgramMismatch {
        low: u32,
        high: u32,
    },
    ProcedureUnavailable,
    GarbageArgs,
    SystemError,
    /// Denied: the server speaks RPC versions `low` to `high` only.
    RpcMismatch {
        low: u32,
        high: u32,
    },
    /// Denied: authentication failed, with RFC 5531's auth_stat.
    AuthError(u32),
}

impl ReplyBody<'_> {
    /// What went wrong, for messages; `None` for a success.
    pub fn problem(&self) -> Option<String> {
        Some(match self {
            ReplyBody::Success(_) => return None,
            ReplyBody::ProgramUnavailable => "the program is not served there".into(),
            ReplyBody::ProgramMismatch { low, high } => {
                format!("the program is served in versions {low} to {high} only")
            }
            ReplyBody::ProcedureUnavailable => "the procedure is not implemented".into(),
            ReplyBody::GarbageArgs => "the server could not decode the arguments".into(),
            ReplyBody::SystemError => "the server had a system error".into(),
            ReplyBody::RpcMismatch { low, high } => {
                format!("the server speaks RPC versions {low} to {high} only")
            }
            ReplyBody::AuthError(stat) => format!("authentication refused (auth_stat {stat})"),
        })
    }
}

/// A reply message: transaction id and body.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reply<'a> {
    pub xid: u32,
    pub body: ReplyBody<'a>,
}

pub fn encode_reply(reply: &Reply<'_>) -> Vec<u8> {
    let mut w = XdrWriter::new();
    w.u32(reply.xid).u32(MSG_REPLY);
    let accepted = |w: &mut XdrWriter, status: u32| {
        w.u32(0).u32(AUTH_NONE).opaque(&[]).u32(status);
    };
    let mut tail: &[u8] = &[];
    match &reply.body {
        ReplyBody::Success(results) => {
            accepted(&mut w, 0);
            tail = results;
        }
        ReplyBody::ProgramUnavailable => accepted(&mut w, 1),
        ReplyBody::ProgramMismatch { low, high } => {
            accepted(&mut w, 2);
            w.u32(*low).u32(*high);
        }
        ReplyBody::ProcedureUnavailable => accepted(&mut w, 3),
        ReplyBody::GarbageArgs => accepted(&mut w, 4),
        ReplyBody::SystemError => accepted(&mut w, 5),
        ReplyBody::RpcMismatch { low, high } => {
            w.u32(1).u32(0).u32(*low).u32(*high);
        }
        ReplyBody::AuthError(stat) => {
            w.u32(1).u32(1).u32(*stat);
        }
    }
    let mut bytes = w.finish();
    bytes.extend_from_slice(tail);
    bytes
}

pub fn decode_reply(message: &[u8]) -> Result<Reply<'_>, RpcError> {
    let mut r = XdrReader::new(message);
    let xid = r.u32("transaction id")?;
    let kind = r.u32("message type")?;
    if kind != MSG_REPLY {
        return Err(RpcError::NotAReply(kind));
    }
    let body = match r.u32("reply status")? {
        0 => {
            r.u32("verifier flavour")?;
            r.opaque("verifier body", MAX_AUTH_BYTES)?;
            match r.u32("accept status")? {
                0 => ReplyBody::Success(r.remaining()),
                1 => ReplyBody::ProgramUnavailable,
                2 => ReplyBody::ProgramMismatch {
                    low: r.u32("lowest version")?,
                    high: r.u32("highest version")?,
                },
                3 => ReplyBody::ProcedureUnavailable,
                4 => ReplyBody::GarbageArgs,
                5 => ReplyBody::SystemError,
                other => return Err(RpcError::BadAcceptStatus(other)),
            }
        }
        1 => match r.u32("reject status")? {
            0 => ReplyBody::RpcMismatch {
                low: r.u32("lowest RPC version")?,
                high: r.u32("highest RPC version")?,
            },
            1 => ReplyBody::AuthError(r.u32("auth status")?),
            other => return Err(RpcError::BadRejectStatus(other)),
        },
        other => return Err(RpcError::BadReplyStatus(other)),
    };
    Ok(Reply { xid, body })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn a_call_has_the_rfc_5531_layout() {
        let header = CallHeader {
            xid: 7,
            program: 100_000,
            version: 2,
            procedure: 3,
        };
        let bytes = encode_call(header, &[0xAA; 4]);
        let words: Vec<u32> = bytes
            .chunks(4)
            .map(|c| u32::from_be_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        assert_eq!(
            words,
            [7, 0, 2, 100_000, 2, 3, 0, 0, 0, 0, 0xAAAA_AAAA],
            "xid, CALL, rpcvers 2, prog, vers, proc, AUTH_NONE cred and verf, args"
        );
        let call = decode_call(&bytes).unwrap();
        assert_eq!(
            (call.header, call.rpc_version, call.args),
            (header, 2, &[0xAA; 4][..])
        );
    }

    #[test]
    fn records_split_into_fragments_and_reassemble() {
        let framed = frame_record(b"0123456789", 4);
        assert_eq!(&framed[..4], &[0, 0, 0, 4]);
        assert_eq!(
            &framed[framed.len() - 6..framed.len() - 2],
            &[0x80, 0, 0, 2]
        );
        let (record, used) = take_record(&framed, 100).unwrap().unwrap();
        assert_eq!(
            (record.as_slice(), used),
            (&b"0123456789"[..], framed.len())
        );
        assert_eq!(take_record(&framed[..framed.len() - 1], 100), Ok(None));
        assert_eq!(
            take_record(&framed, 9),
            Err(RpcError::RecordTooLong { limit: 9 })
        );
        // A header claiming 2 GB is refused at once, not waited for.
        assert_eq!(
            take_record(&[0xff, 0xff, 0xff, 0xff], 1 << 20),
            Err(RpcError::RecordTooLong { limit: 1 << 20 })
        );
    }

    fn arb_body() -> impl Strategy<Value = (u8, u32, u32, Vec<u8>)> {
        (
            0u8..8,
            any::<u32>(),
            any::<u32>(),
            proptest::collection::vec(any::<u8>(), 0..32),
        )
    }

    proptest! {
        #[test]
        fn replies_round_trip((kind, low, high, results) in arb_body(), xid in any::<u32>()) {
            let body = match kind {
                0 => ReplyBody::Success(&results),
                1 => ReplyBody::ProgramUnavailable,
                2 => ReplyBody::ProgramMismatch { low, high },
                3 => ReplyBody::ProcedureUnavailable,
                4 => ReplyBody::GarbageArgs,
                5 => ReplyBody::SystemError,
                6 => ReplyBody::RpcMismatch { low, high },
                _ => ReplyBody::AuthError(low),
            };
            let reply = Reply { xid, body };
            let bytes = encode_reply(&reply);
            prop_assert_eq!(decode_reply(&bytes), Ok(reply));
        }

        #[test]
        fn framing_round_trips(message in proptest::collection::vec(any::<u8>(), 0..300),
                               max_fragment in 1usize..64) {
            let framed = frame_record(&message, max_fragment);
            let (record, used) = take_record(&framed, 300).unwrap().unwrap();
            prop_assert_eq!(record, message);
            prop_assert_eq!(used, framed.len());
        }

        #[test]
        fn any_bytes_decode_or_fail_without_panic(bytes in proptest::collection::vec(any::<u8>(), 0..80)) {
            let _ = decode_call(&bytes);
            let _ = decode_reply(&bytes);
            let _ = take_record(&bytes, 64);
        }
    }
}
