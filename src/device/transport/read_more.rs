//! One read from a byte stream appended to what a framed decoder already holds: what the
//! VXI-11 record reader and the HiSLIP message reader share between their framings.

use std::io::{self, Read};

/// Read once from `stream` into `pending` (retrying an interrupted read). The end of the
/// stream is `UnexpectedEof`, saying whether it cut a `unit` (e.g. "record") in the middle; a
/// timeout passes through as the stream reports it.
pub fn read_more(stream: &mut impl Read, pending: &mut Vec<u8>, unit: &str) -> io::Result<()> {
    let mut chunk = [0u8; 64 * 1024];
    let n = loop {
        match stream.read(&mut chunk) {
            Ok(n) => break n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    };
    if n == 0 {
        let message = if pending.is_empty() {
            "the peer closed the connection".to_string()
        } else {
            format!("the peer closed the connection in the middle of a {unit}")
        };
        return Err(io::Error::new(io::ErrorKind::UnexpectedEof, message));
    }
    pending.extend_from_slice(&chunk[..n]);
    Ok(())
}
