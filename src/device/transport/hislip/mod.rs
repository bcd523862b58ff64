//! HiSLIP (IVI-6.1, High-Speed LAN Instrument Protocol), what `TCPIP0::HOST::hislip0::INSTR`
//! names: two TCP connections to port 4880 (a synchronous channel for the instrument's
//! messages, an asynchronous one for device clear, locks and the status byte), each carrying
//! 16-byte-header messages. The codec is pure and fuzzed ([`message`]); [`message_io`] moves
//! messages over a stream, and [`client`] is the transport.

pub mod client;
pub mod message;
pub mod message_io;

pub use client::{HislipOpenError, HislipTransport, LockInfo, Released};
