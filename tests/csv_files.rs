//! Every CSV the repository ships, and every CSV `granrec bench --quick`
//! writes, parses with a CSV reader, each row with the header's number of
//! fields (a name holding a comma, written unquoted, breaks its row).

use std::path::{Path, PathBuf};

fn csv_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            csv_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "csv") {
            out.push(p);
        }
    }
}

/// Reads a CSV file; returns its number of data rows, failing on any row
/// whose field count differs from the header's.
fn check(p: &Path) -> usize {
    let mut r = csv::ReaderBuilder::new()
        .flexible(true)
        .from_path(p)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let width = r.headers().unwrap().len();
    let mut rows = 0;
    for (i, rec) in r.records().enumerate() {
        let rec = rec.unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert_eq!(
            rec.len(),
            width,
            "{} row {}: {} fields, the header has {width}: {rec:?}",
            p.display(),
            i + 1,
            rec.len()
        );
        rows += 1;
    }
    rows
}

#[test]
fn every_committed_csv_parses_with_the_header_field_count() {
    let mut files = Vec::new();
    csv_files(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("docs"),
        &mut files,
    );
    // docs/bench (5 files) and two figure directories (13 each).
    assert!(files.len() >= 5 + 2 * 13, "found only {files:?}");
    for p in &files {
        assert!(check(p) > 0, "{} has no data row", p.display());
    }
}

#[test]
fn bench_writes_csv_a_reader_parses() {
    // The quick suite, into a temporary directory: its effects table names
    // hold commas ("CD, paper law (θc = 40°)").
    let d = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_granrec"))
        .args(["bench", "--quick", "--out", d.path().to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut files = Vec::new();
    csv_files(d.path(), &mut files);
    assert_eq!(files.len(), 5, "{files:?}");
    for p in &files {
        assert!(check(p) > 0, "{} has no data row", p.display());
    }
    let effects = std::fs::read_to_string(d.path().join("bench/effects.csv")).unwrap();
    assert!(
        effects.contains("\"CD, paper law (θc = 40°)\""),
        "a name with a comma is quoted: {effects}"
    );
}
