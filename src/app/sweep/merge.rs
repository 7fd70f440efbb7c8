//! Merging the results files of shards into one, in canonical order.

use super::*;

/// A run without what legitimately differs between two computations of it
/// (the wall time, its index in the sweep that made it, the version) and
/// without what one computation may add to it (the statics verdict of
/// `sweep --statics`, the `p_theta` older sweeps left out).
pub(crate) fn physics(v: &Value) -> Value {
    let mut v = v.clone();
    if let Some(o) = v.as_object_mut() {
        for k in ["wall_s", "index", "granrec_version", "statics", "p_theta"] {
            o.remove(k);
        }
    }
    v
}

/// What a merge did.
#[derive(Debug, Default)]
pub struct MergeReport {
    pub runs: usize,
    /// Runs found in more than one input (the same run: kept once).
    pub duplicates: usize,
    /// Inputs whose incomplete last line was left out.
    pub torn: Vec<PathBuf>,
}

/// Combines results files (shards, or several sweeps) into one new results
/// file in canonical order. The same key twice must be the same run (equal
/// but for wall time, index and version): two different runs under one key
/// are an error naming the key and both files. `out` must not exist unless
/// it is one of the inputs (its runs are then part of the merge). An
/// existing `out` is held under the sweeps' lock for the whole merge, and
/// refused if a sweep (or another merge) holds it: the sweep would keep
/// appending to the file the merge replaces, and its runs would be lost.
pub fn merge(inputs: &[PathBuf], out: &Path) -> Result<MergeReport> {
    ensure!(!inputs.is_empty(), "merge: no input files");
    let out_is_input = inputs
        .iter()
        .any(|p| p == out || (p.exists() && out.exists() && same_path(p, out)));
    ensure!(
        !out.exists() || out_is_input,
        "merge: --out {} exists; choose a new file, or list it among the inputs to merge into it",
        out.display()
    );
    let held = match out.exists() {
        true => Some(lock(out, false)?),
        false => None,
    };
    let mut by_key: BTreeMap<String, (PathBuf, usize)> = BTreeMap::new();
    let mut all: Vec<Run> = Vec::new();
    let mut report = MergeReport::default();
    for p in inputs {
        ensure!(p.exists(), "merge: no such file {}", p.display());
        let found = read_results(p)?;
        if found.torn.is_some() {
            report.torn.push(p.clone());
        }
        for r in found.runs {
            if let Some((q, i)) = by_key.get(&r.key) {
                let first = &all[*i];
                ensure!(
                    physics(&first.value) == physics(&r.value),
                    "merge: two different runs under key {}: {} line {} and {} line {}",
                    r.key,
                    q.display(),
                    first.line,
                    p.display(),
                    r.line
                );
                report.duplicates += 1;
                // The copy that carries more (a statics verdict, p(θ)) is kept.
                if fields(&r.value) > fields(&first.value) {
                    all[*i] = r;
                }
                continue;
            }
            by_key.insert(r.key.clone(), (p.clone(), all.len()));
            all.push(r);
        }
    }
    // Line numbers break ties only within one file; renumber in input order.
    for (i, r) in all.iter_mut().enumerate() {
        r.line = i;
    }
    report.runs = all.len();
    write_canonical(out, all, held.is_none())?;
    drop(held);
    Ok(report)
}

/// How many fields a record has.
pub(crate) fn fields(v: &Value) -> usize {
    v.as_object().map_or(0, |o| o.len())
}

pub(super) fn same_path(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}
