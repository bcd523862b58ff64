//! Finding VXI-11 instruments by asking every portmapper on the network at once: one ONC RPC
//! call over UDP (RFC 5531 with no record marking: a datagram is one message) to the
//! portmapper's port at a broadcast address, PMAPPROC_GETPORT for DEVICE_CORE (program
//! 0x0607AF, version 1, TCP; RFC 1833). Every host whose portmapper knows that program answers
//! with its core channel's port; hosts with a portmapper but no VXI-11 server answer port 0 and
//! are not listed. Pure parts: the call's bytes and the reading of one answer.

use super::udp_exchange;
use crate::device::transport::vxi11::messages::{DEVICE_CORE_PROGRAM, DEVICE_CORE_VERSION};
use crate::device::transport::vxi11::portmap::{
    IPPROTO_TCP, Mapping, PMAPPROC_GETPORT, PORTMAP_PROGRAM, PORTMAP_VERSION, decode_port,
};
use crate::device::transport::vxi11::rpc::{CallHeader, ReplyBody, decode_reply, encode_call};
use std::io;
use std::net::{IpAddr, SocketAddr};
use std::time::Duration;

/// A host whose portmapper answered with a VXI-11 core port.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Vxi11Host {
    pub address: IpAddr,
    pub core_port: u16,
}

/// The GETPORT call for DEVICE_CORE version 1 over TCP, transaction id `xid`.
pub fn getport_call(xid: u32) -> Vec<u8> {
    let mapping = Mapping {
        program: DEVICE_CORE_PROGRAM,
        version: DEVICE_CORE_VERSION,
        protocol: IPPROTO_TCP,
        port: 0,
    };
    encode_call(
        CallHeader {
            xid,
            program: PORTMAP_PROGRAM,
            version: PORTMAP_VERSION,
            procedure: PMAPPROC_GETPORT,
        },
        &mapping.encode(),
    )
}

/// The core port one datagram answers to call `xid` with; `None` for anything else (another
/// transaction, a refusal, port 0, a port beyond 65535, bytes that are not a reply).
pub fn core_port_in(answer: &[u8], xid: u32) -> Option<u16> {
    let reply = decode_reply(answer).ok()?;
    if reply.xid != xid {
        return None;
    }
    let ReplyBody::Success(results) = reply.body else {
        return None;
    };
    match u16::try_from(decode_port(results).ok()?) {
        Ok(0) | Err(_) => None,
        Ok(port) => Some(port),
    }
}

/// Ask every portmapper `target` reaches (a broadcast address and port 111, or one host) and
/// list the VXI-11 hosts that answer within `wait`, each once, by address.
pub fn scan(target: SocketAddr, wait: Duration) -> io::Result<Vec<Vxi11Host>> {
    // Any id will do (RFC 5531 asks only that a client's calls differ); the process id keeps two
    // scanners on one machine apart.
    let xid = 0x5643_0000 ^ std::process::id();
    let answers = udp_exchange::ask(target, &getport_call(xid), wait)?;
    let mut hosts: Vec<Vxi11Host> = Vec::new();
    for (bytes, from) in answers {
        if let Some(core_port) = core_port_in(&bytes, xid)
            && !hosts.iter().any(|h| h.address == from.ip())
        {
            hosts.push(Vxi11Host {
                address: from.ip(),
                core_port,
            });
        }
    }
    Ok(hosts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::transport::vxi11::portmap::encode_port;
    use crate::device::transport::vxi11::rpc::{Reply, decode_call, encode_reply};
    use proptest::prelude::*;

    #[test]
    fn the_call_asks_the_portmapper_for_device_core_over_tcp() {
        let bytes = getport_call(9);
        let call = decode_call(&bytes).unwrap();
        assert_eq!(
            (
                call.header.program,
                call.header.version,
                call.header.procedure
            ),
            (100_000, 2, 3)
        );
        assert_eq!(
            Mapping::decode(call.args).unwrap(),
            Mapping {
                program: 0x0607AF,
                version: 1,
                protocol: 6,
                port: 0
            }
        );
    }

    #[test]
    fn only_a_matching_success_with_a_port_is_a_vxi11_host() {
        let reply = |xid, body| encode_reply(&Reply { xid, body });
        let port = encode_port(40_111);
        assert_eq!(
            core_port_in(&reply(9, ReplyBody::Success(&port)), 9),
            Some(40_111)
        );
        assert_eq!(core_port_in(&reply(8, ReplyBody::Success(&port)), 9), None);
        let zero = encode_port(0);
        assert_eq!(core_port_in(&reply(9, ReplyBody::Success(&zero)), 9), None);
        let huge = encode_port(70_000);
        assert_eq!(core_port_in(&reply(9, ReplyBody::Success(&huge)), 9), None);
        assert_eq!(
            core_port_in(&reply(9, ReplyBody::ProgramUnavailable), 9),
            None
        );
        assert_eq!(core_port_in(b"garbage", 9), None);
    }

    proptest! {
        #[test]
        fn any_datagram_is_read_without_panic(bytes in proptest::collection::vec(any::<u8>(), 0..64)) {
            let _ = core_port_in(&bytes, 9);
        }
    }
}
