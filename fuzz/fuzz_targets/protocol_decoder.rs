//! The firmware protocol's decoders (firmware/protocol) on arbitrary bytes, fed through the
//! stream splitter as the firmware and host do: never a panic, and whatever decodes re-encodes to
//! a frame that decodes to the same message.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tprf_protocol::{FrameReader, MAX_FRAME_LEN, Request, Response};

fuzz_target!(|data: &[u8]| {
    let mut reader = FrameReader::<MAX_FRAME_LEN>::new();
    let mut out = vec![0u8; MAX_FRAME_LEN];
    for &b in data.iter().chain(core::iter::once(&0)) {
        let Some(Ok(frame)) = reader.push(b) else {
            continue;
        };
        let mut copy = frame.to_vec();
        if let Ok((tag, req)) = Request::decode(frame) {
            let n = req
                .encode(tag, &mut out)
                .expect("MAX_FRAME_LEN holds any request");
            assert_eq!(Request::decode(&mut out[..n]), Ok((tag, req)));
        }
        if let Ok((tag, resp)) = Response::decode(&mut copy) {
            let n = resp
                .encode(tag, &mut out)
                .expect("MAX_FRAME_LEN holds any response");
            let (tag2, back) = Response::decode(&mut out[..n]).expect("re-encoded frame decodes");
            assert_eq!(back, resp);
            assert!(tag2 == tag || matches!(resp, Response::Histogram(_)));
        }
    }
});
