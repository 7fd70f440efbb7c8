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

#[test]
fn the_documented_scene_is_the_default_scene() {
    // docs/scenes.md lists every key with its default: it must parse and
    // equal Scene::default(), so the documentation cannot drift.
    let doc = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/scenes.md"),
    )
    .unwrap();
    let start = doc.find("```toml\n").expect("a toml block") + 8;
    let end = start + doc[start..].find("```").unwrap();
    let scene =
        Scene::from_toml(&doc[start..end]).unwrap_or_else(|e| panic!("docs/scenes.md: {e:#}"));
    assert_eq!(scene, Scene::default());
}
