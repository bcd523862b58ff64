//! The portmapper (RFC 1833, program 100000 version 2) as far as VXI-11 needs it: GETPORT,
//! which maps a program, version and protocol to the TCP port the program listens on. Pure:
//! the call's arguments and the reply's result as XDR.

use super::xdr::{XdrError, XdrReader, XdrWriter};

/// The portmapper's program number (RFC 1833).
pub const PORTMAP_PROGRAM: u32 = 100_000;
pub const PORTMAP_VERSION: u32 = 2;
/// The well-known port of the portmapper (RFC 1833); binding it needs root on most systems.
pub const PORTMAP_PORT: u16 = 111;
/// PMAPPROC_NULL: does nothing, answers nothing (a ping).
pub const PMAPPROC_NULL: u32 = 0;
/// PMAPPROC_GETPORT: the port of (program, version, protocol), 0 when not registered.
pub const PMAPPROC_GETPORT: u32 = 3;
/// The protocol numbers a mapping names (RFC 1833: IPPROTO_TCP, IPPROTO_UDP).
pub const IPPROTO_TCP: u32 = 6;
pub const IPPROTO_UDP: u32 = 17;

/// A mapping: what GETPORT asks about (its `port` is ignored in the call).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Mapping {
    pub program: u32,
    pub version: u32,
    pub protocol: u32,
    pub port: u32,
}

impl Mapping {
    pub fn encode(&self) -> Vec<u8> {
        XdrWriter::new()
            .u32(self.program)
            .u32(self.version)
            .u32(self.protocol)
            .u32(self.port)
            .finish()
    }

    pub fn decode(args: &[u8]) -> Result<Mapping, XdrError> {
        let mut r = XdrReader::new(args);
        Ok(Mapping {
            program: r.u32("program")?,
            version: r.u32("version")?,
            protocol: r.u32("protocol")?,
            port: r.u32("port")?,
        })
    }
}

/// GETPORT's result: one unsigned integer, the port (0: not registered).
pub fn encode_port(port: u32) -> Vec<u8> {
    XdrWriter::new().u32(port).finish()
}

pub fn decode_port(results: &[u8]) -> Result<u32, XdrError> {
    XdrReader::new(results).u32("port")
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn mappings_and_ports_round_trip(program in any::<u32>(), version in any::<u32>(),
                                         protocol in any::<u32>(), port in any::<u32>()) {
            let m = Mapping { program, version, protocol, port };
            prop_assert_eq!(Mapping::decode(&m.encode()), Ok(m));
            prop_assert_eq!(decode_port(&encode_port(port)), Ok(port));
        }
    }
}
