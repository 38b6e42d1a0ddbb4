//! The model-set loader on a byte buffer. The first byte chooses the mode: odd fixes the trailing
//! checksum up first (so the fuzzer explores the header, section table and basis checks behind
//! it), even checks the bytes as they are. Never panics; a loaded set saves back to bytes that load
//! to the same set.
#![no_main]

use libfuzzer_sys::fuzz_target;
use softpca::models::ModelSet;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let mut bytes = rest.to_vec();
    if mode & 1 == 1 {
        softpca_fuzz_common::fix_model_checksum(&mut bytes);
    }
    let name = Path::new("fuzz.spca");
    let Ok(set) = ModelSet::from_bytes(&bytes, name) else {
        return;
    };
    let again = set.to_bytes().expect("serialize");
    let back = ModelSet::from_bytes(&again, name).expect("reload");
    assert!(back.to_bytes().expect("serialize") == again, "save → load → save changed the bytes");
    assert_eq!(back.full.meta(), set.full.meta());
    assert_eq!(back.soft.meta(), set.soft.meta());
});
