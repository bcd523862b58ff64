//! The DNS decoder on arbitrary bytes, as `tprf devices --lan` reads mDNS answers from the
//! network and the mock's responder reads queries; the portmapper broadcast's answer reader
//! too. None may panic, and a message that decodes must encode (names whole) to bytes that
//! decode to the same message.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tprf::device::lan::dns::{decode, encode};
use tprf::device::lan::dns_sd::instances;
use tprf::device::lan::portmap_broadcast::core_port_in;

fuzz_target!(|data: &[u8]| {
    if let Ok(message) = decode(data) {
        if let Ok(bytes) = encode(&message) {
            assert_eq!(decode(&bytes), Ok(message.clone()));
        }
        let from = std::net::IpAddr::from([127, 0, 0, 1]);
        for instance in instances(&[(message, from)]) {
            let _ = instance.resource();
        }
    }
    let _ = core_port_in(data, 0x5643_0000);
});
