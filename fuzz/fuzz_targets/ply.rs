//! Any bytes given to the PLY reader: an error or a cloud, never a panic, a hang or an
//! allocation beyond the input's size; and whatever reads must survive a write/read round trip.
#![no_main]

use std::path::Path;

use gpsort_cloud::io::{PlyEncoding, ply};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("fuzz.ply");
    let Ok((cloud, _)) = ply::parse(data, path) else {
        return;
    };
    for enc in [
        PlyEncoding::Ascii,
        PlyEncoding::BinaryLittleEndian,
        PlyEncoding::BinaryBigEndian,
    ] {
        // Clouds with 64-bit integer fields cannot be PLY; the reader never makes them.
        let bytes = ply::to_bytes(&cloud, enc, path).expect("PLY-read clouds are writable");
        let (back, _) = ply::parse(&bytes, path).expect("gpsort reads what it writes");
        assert_eq!(back.len(), cloud.len());
        assert_eq!(back.validity(), cloud.validity());
        assert_eq!(back.labels(), cloud.labels());
        assert_eq!(back.rgba(), cloud.rgba());
    }
});
