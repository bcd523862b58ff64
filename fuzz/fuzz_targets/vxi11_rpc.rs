//! The ONC RPC and VXI-11 decoders on arbitrary bytes, as the client reads a server's replies
//! and the mock's server reads a client's calls: record marking, call and reply headers, the
//! portmapper's mapping and every VXI-11 message. None may panic, and whatever decodes must
//! encode back to bytes that decode to the same value.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tprf::device::transport::vxi11::messages::{
    CreateLink, CreateLinkResponse, MAX_DEVICE_NAME, DeviceRead, DeviceReadResponse, DeviceWrite, Generic, Lock,
    ReadStbResponse,
};
use tprf::device::transport::vxi11::portmap::Mapping;
use tprf::device::transport::vxi11::rpc::{
    decode_call, decode_reply, encode_reply, frame_record, take_record,
};

fuzz_target!(|data: &[u8]| {
    if let Ok(Some((record, used))) = take_record(data, 4096) {
        assert!(used <= data.len() && record.len() <= 4096);
        let (again, _) = take_record(&frame_record(&record, 1000), 4096).unwrap().unwrap();
        assert_eq!(again, record);
    }
    if let Ok(call) = decode_call(data) {
        assert!(call.args.len() <= data.len());
    }
    if let Ok(reply) = decode_reply(data) {
        assert_eq!(decode_reply(&encode_reply(&reply)), Ok(reply));
    }
    if let Ok(m) = Mapping::decode(data) {
        assert_eq!(Mapping::decode(&m.encode()), Ok(m));
    }
    if let Ok(m) = CreateLink::decode(data) {
        // Device names are read lossily as UTF-8 (a replaced byte grows to three): the value
        // read back is the same while it still fits the limit.
        if m.device.len() <= MAX_DEVICE_NAME {
            assert_eq!(CreateLink::decode(&m.encode()), Ok(m));
        }
    }
    if let Ok(m) = CreateLinkResponse::decode(data) {
        assert_eq!(CreateLinkResponse::decode(&m.encode()), Ok(m));
    }
    if let Ok(m) = DeviceWrite::decode(data, 1024) {
        assert_eq!(DeviceWrite::decode(&m.encode(), 1024), Ok(m));
    }
    if let Ok(m) = DeviceRead::decode(data) {
        assert_eq!(DeviceRead::decode(&m.encode()), Ok(m));
    }
    if let Ok(m) = DeviceReadResponse::decode(data, 1024) {
        assert_eq!(DeviceReadResponse::decode(&m.encode(), 1024), Ok(m));
    }
    if let Ok(m) = Generic::decode(data) {
        assert_eq!(Generic::decode(&m.encode()), Ok(m));
    }
    if let Ok(m) = Lock::decode(data) {
        assert_eq!(Lock::decode(&m.encode()), Ok(m));
    }
    if let Ok(m) = ReadStbResponse::decode(data) {
        assert_eq!(ReadStbResponse::decode(&m.encode()), Ok(m));
    }
});
