//! Every scene file shipped in recordings/ parses, validates and keeps the
//! paper's protocol where it says so.
use granrec::scene::Scene;

#[test]
fn shipped_scenes_are_valid() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings");
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let s = Scene::from_file(&p).unwrap_or_else(|e| panic!("{}: {e:#}", p.display()));
            s.validate()
                .unwrap_or_else(|e| panic!("{}: {e:#}", p.display()));
            n += 1;
        }
    }
    assert!(n >= 3, "expected the showcase scenes, found {n}");
}
