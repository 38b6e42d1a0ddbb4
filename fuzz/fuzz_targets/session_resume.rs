//! `EditSession::resume` on session JSON, against small-grid models and a real table
//! (`softpca_fuzz_common::SESSION_GRID`, so that opening a session is cheap). The
//! JSON is resumed as given (digest checks), then with the fixture's digests put in so the fuzzer
//! explores histories and options. A resumed session must not panic when it is displayed, undone,
//! redone, evaluated and saved again.
#![no_main]

use libfuzzer_sys::fuzz_target;
use softpca::EditSession;
use softpca_edit::session::SavedSession;

fuzz_target!(
    // Load (or train) the models once, before libFuzzer starts timing units.
    init: {
        let _ = softpca_fuzz_common::resume_fixture();
    },
    |data: &[u8]| run(data)
);

fn run(data: &[u8]) {
    let Some(fx) = softpca_fuzz_common::resume_fixture() else {
        return;
    };
    let Ok(mut saved) = serde_json::from_slice::<SavedSession>(data) else {
        return;
    };
    // As given (the digest checks), unless its digests are the fixture's: then it is the resume
    // below.
    if saved.table_digest != fx.saved.table_digest || saved.models_digest != fx.saved.models_digest
    {
        let _ = EditSession::resume(fx.models.clone(), fx.table.clone(), saved.clone());
    }
    saved.table_digest = fx.saved.table_digest;
    saved.models_digest = fx.saved.models_digest;
    let Ok(mut s) = EditSession::resume(fx.models.clone(), fx.table.clone(), saved) else {
        return;
    };
    let _ = s.attributes();
    let _ = s.evaluation_of(s.current());
    let (table, _) = s.table();
    assert_eq!(table.grid(), fx.table.grid());
    while s.undo() {}
    let _ = s.table();
    while s.redo() {}
    let _ = s.navigate(s.current());
    let json = serde_json::to_vec(&s.save()).expect("save");
    let again: SavedSession = serde_json::from_slice(&json).expect("re-read");
    EditSession::resume(fx.models.clone(), fx.table.clone(), again).expect("resume again");
}
