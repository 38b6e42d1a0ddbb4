//! The MERL reader on a byte buffer: never panics; a table it accepts holds only finite values
//! that are ≥ 0 or the invalid marker, and encodes back to bytes that decode to the same table.
#![no_main]

use brdf_core::io::{encode_merl, read_merl_from_bytes};
use brdf_core::merl::INVALID_VALUE;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let name = Path::new("fuzz.binary");
    let Ok(table) = read_merl_from_bytes(data, name) else {
        return;
    };
    for v in table.values() {
        assert!(v.is_finite() && (*v >= 0.0 || *v == INVALID_VALUE), "{v}");
    }
    for flat in 0..table.grid().cell_count() {
        let valid = table.is_valid(flat);
        assert_eq!(table.cell_rgb(flat).is_some(), valid);
    }
    let again = read_merl_from_bytes(&encode_merl(&table), name).expect("re-read");
    assert_eq!(again, table);
});
