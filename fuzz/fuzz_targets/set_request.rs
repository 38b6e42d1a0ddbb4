//! The `--set NAME=VALUE` parser on arbitrary text, one request per line: never panics; an accepted
//! request has a finite target in its range, prints as text that parses back to itself, and
//! resolves into [0, 1] from any current values.
#![no_main]

use libfuzzer_sys::fuzz_target;
use softpca_perceptual::attributes::ATTRIBUTE_COUNT;
use softpca_edit::{request::EditRequest, request::Target};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let lines: Vec<&str> = text.lines().collect();
    let _ = EditRequest::parse_all(&lines);
    for line in lines {
        let Ok(r) = EditRequest::parse(line) else {
            continue;
        };
        match r.target {
            Target::Absolute(v) => assert!((0.0..=1.0).contains(&v)),
            Target::Relative(d) => assert!((-1.0..=1.0).contains(&d)),
        }
        let shown = r.to_string();
        assert_eq!(EditRequest::parse(&shown), Ok(r), "{line:?} → {shown:?}");
        for cur in [0.0, 0.37, 1.0] {
            let v = r.resolve(&[cur; ATTRIBUTE_COUNT]);
            assert!((0.0..=1.0).contains(&v));
        }
    }
});
