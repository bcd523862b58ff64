//! VXI-11 (VXIbus TCP/IP Instrument Protocol, rev. 1.0): SCPI over ONC RPC on TCP, what most
//! LAN instruments answer as `TCPIP0::HOST::INSTR`. The codecs are pure and fuzzed: XDR
//! ([`xdr`]), ONC RPC records, calls and replies ([`rpc`]), the portmapper's GETPORT
//! ([`portmap`]) and VXI-11's own messages ([`messages`]); [`record_io`] moves records over a
//! stream, and [`client`] is the transport.

pub mod client;
pub mod messages;
pub mod portmap;
pub mod record_io;
pub mod rpc;
pub mod xdr;

pub use client::{CorePort, Vxi11OpenError, Vxi11Transport};
