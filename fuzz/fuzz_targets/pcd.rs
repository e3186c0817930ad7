//! Any bytes given to the PCD reader: an error or a cloud, never a panic, a hang or an
//! allocation beyond the input's size; and whatever reads must survive a write/read round trip.
#![no_main]

use std::path::Path;

use gpsort_cloud::io::{PcdEncoding, pcd};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("fuzz.pcd");
    let Ok((cloud, _)) = pcd::parse(data, path) else {
        return;
    };
    for enc in [
        PcdEncoding::Ascii,
        PcdEncoding::Binary,
        PcdEncoding::BinaryCompressed,
    ] {
        let bytes = pcd::to_bytes(&cloud, enc);
        let (back, _) = pcd::parse(&bytes, path).expect("gpsort reads what it writes");
        assert_eq!(back.len(), cloud.len());
        assert_eq!(back.validity(), cloud.validity());
        assert_eq!(back.labels(), cloud.labels());
        assert_eq!(back.rgba(), cloud.rgba());
        assert_eq!(back.extra_fields().len(), cloud.extra_fields().len());
    }
});
