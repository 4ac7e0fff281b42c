//! Cross-validation over whole recordings: how a tuned setting earns its place
//! (`ins-cli eval --folds K`, docs/navigation.md, "Cross-validation").
//!
//! Three pure parts, no I/O:
//!
//! - [`assign_folds`]: the recordings, each a group of its own (a recording is
//!   never split), dealt into K folds by a seeded shuffle. The recordings are
//!   first sorted by name, so the folds do not depend on the order they were
//!   given in; then shuffled by Fisher–Yates with the generator of the
//!   simulator ([`crate::sim::rng::Rng`], stream 0 of the seed); then dealt
//!   round-robin (the first shuffled recording into fold 1, the second into
//!   fold 2, …), so fold sizes differ by at most one. The seed
//!   [`DEFAULT_FOLD_SEED`] (18, issue 18's seed, also that of
//!   `tools/cv_stance_height.py`) is the default of `--fold-seed`.
//! - [`Space`]: the declared search space, a small TOML file of configuration
//!   overlays (named candidates and/or a grid of dotted keys), applied onto a
//!   base configuration with the checks of [`Config::set`]. The base itself is
//!   always candidate 0, `default`.
//! - [`cross_validate`]: given every candidate's loss on every recording (a
//!   [`LossTable`], evaluated once), each fold is scored with the candidate of
//!   the lowest mean loss over the *other* folds' recordings (ties: the one
//!   declared first, so the base wins a tie); the cross-validated mean is the
//!   mean of the fold scores. Beside it the in-sample means: of the base, and
//!   of the candidate that is best over all recordings.

use crate::config::{Config, ConfigError};
use serde::{Deserialize, Serialize};

/// The seed of the fold assignment when none is given.
pub const DEFAULT_FOLD_SEED: u64 = 18;

/// The name of candidate 0, the base configuration without an overlay.
pub const BASE_CANDIDATE: &str = "default";

/// An error of cross-validation: its inputs, or the search space.
#[derive(Debug, thiserror::Error)]
pub enum CvError {
    /// The fold count cannot split these recordings.
    #[error(
        "{folds} folds need at least 2 folds and at most one fold per recording ({recordings} recordings)"
    )]
    Folds {
        /// Folds asked for.
        folds: usize,
        /// Recordings available.
        recordings: usize,
    },
    /// The search space text did not parse or named an unknown field.
    #[error("search space: {0}")]
    Toml(#[from] toml::de::Error),
    /// The search space is malformed.
    #[error("search space: {0}")]
    Space(String),
    /// A candidate's overlay cannot be applied to the configuration.
    #[error("search space, candidate `{candidate}`: {source}")]
    Candidate {
        /// The candidate's name.
        candidate: String,
        /// What the configuration said.
        source: ConfigError,
    },
    /// The loss table's shape does not match its names.
    #[error("loss table: {0}")]
    Table(String),
}

/// Fold index (0-based) of each recording of `names`, in the order given.
///
/// ```
/// let names = ["a", "b", "c", "d", "e"];
/// let folds = ins_core::cv::assign_folds(&names, 2, 18).unwrap();
/// assert_eq!(folds.len(), 5);
/// assert_eq!(folds.iter().filter(|&&f| f == 0).count(), 3); // sizes 3 and 2
/// assert_eq!(folds, ins_core::cv::assign_folds(&["e", "d", "c", "b", "a"], 2, 18).unwrap()
///     .into_iter().rev().collect::<Vec<_>>()); // the order given does not matter
/// ```
pub fn assign_folds<S: AsRef<str>>(names: &[S], folds: usize, seed: u64) -> Result<Vec<usize>, CvError> {
    let n = names.len();
    if folds < 2 || folds > n {
        return Err(CvError::Folds { folds, recordings: n });
    }
    let mut order: Vec<usize> = (0..n).collect();
    // by name, equal names in the order given
    order.sort_by(|&a, &b| names[a].as_ref().cmp(names[b].as_ref()).then(a.cmp(&b)));
    let mut rng = crate::sim::rng::Rng::new(seed, 0);
    for i in (1..n).rev() {
        // the modulo bias of a 64-bit draw over at most a few thousand items is negligible
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        order.swap(i, j);
    }
    let mut fold = vec![0; n];
    for (pos, &rec) in order.iter().enumerate() {
        fold[rec] = pos % folds;
    }
    Ok(fold)
}

/// Which of a recording's two losses selects the candidate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Loss {
    /// The horizontal figure (ARMSE-2D, closed-loop error 2D).
    #[default]
    #[serde(rename = "2d")]
    TwoD,
    /// The figure with the height (ARMSE-3D, closed-loop error 3D).
    #[serde(rename = "3d")]
    ThreeD,
}

impl Loss {
    fn index(self) -> usize {
        match self {
            Loss::TwoD => 0,
            Loss::ThreeD => 1,
        }
    }
}

/// One candidate of a search space: a name and the dotted keys it sets.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// Unique name.
    pub name: String,
    /// Dotted key and value, in the order they are set.
    pub set: Vec<(String, toml::Value)>,
}

/// A declared search space: the candidates beside the base configuration, and
/// the loss that selects among them.
///
/// The file format (docs/navigation.md, "Cross-validation"; the shipped one
/// is `configs/cv-space.toml`):
///
/// ```
/// let space = ins_core::cv::Space::from_toml(r#"
///     loss = "2d"                 # or "3d"; default "2d"
///
///     [[candidate]]               # a named overlay; keys dotted or as tables
///     name = "low zupt sigma"
///     set = { "eskf.filter.zupt_sigma" = 0.005 }
///
///     [[grid]]                    # every combination of the grid's axes,
///     key = "detector.adaptive.factor"   # the first axis the slowest
///     values = [2.5, 3.5]
/// "#).unwrap();
/// let names: Vec<&str> = space.candidates.iter().map(|c| c.name.as_str()).collect();
/// assert_eq!(names, ["low zupt sigma", "detector.adaptive.factor=2.5", "detector.adaptive.factor=3.5"]);
/// let configs = space.configs(&ins_core::Config::default()).unwrap();
/// assert_eq!(configs[0].0, "default"); // the base, candidate 0
/// assert_eq!(configs[3].1.detector.adaptive.factor, 3.5);
/// ```
///
/// Named candidates come first, in the order written, then the grid's
/// combinations, named `key=value, key=value`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Space {
    /// The selecting loss.
    pub loss: Loss,
    /// The candidates, without the base.
    pub candidates: Vec<Candidate>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SpaceFile {
    #[serde(default)]
    loss: Loss,
    #[serde(default)]
    candidate: Vec<CandidateFile>,
    #[serde(default)]
    grid: Vec<AxisFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CandidateFile {
    name: String,
    set: toml::Table,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AxisFile {
    key: String,
    values: Vec<toml::Value>,
}

/// `table` as dotted keys: `{eskf = {filter = {zupt_sigma = 1}}}` and
/// `{"eskf.filter.zupt_sigma" = 1}` both give `eskf.filter.zupt_sigma`.
fn flatten(prefix: &str, table: toml::Table, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in table {
        let key = if prefix.is_empty() { k } else { format!("{prefix}.{k}") };
        match v {
            toml::Value::Table(t) => flatten(&key, t, out),
            v => out.push((key, v)),
        }
    }
}

impl Space {
    /// Parse a search space. A malformed space (no candidate, a repeated
    /// name, an empty grid axis, a repeated key) is an error; whether the keys
    /// exist is decided by [`Space::configs`] against a configuration.
    pub fn from_toml(text: &str) -> Result<Space, CvError> {
        let file: SpaceFile = toml::from_str(text)?;
        let bad = |m: String| Err(CvError::Space(m));
        let mut candidates = Vec::new();
        for c in file.candidate {
            let mut set = Vec::new();
            flatten("", c.set, &mut set);
            if set.is_empty() {
                return bad(format!("candidate `{}` sets no key", c.name));
            }
            candidates.push(Candidate { name: c.name, set });
        }
        let mut combos: Vec<Vec<(String, toml::Value)>> =
            if file.grid.is_empty() { vec![] } else { vec![vec![]] };
        for (i, axis) in file.grid.iter().enumerate() {
            if axis.values.is_empty() {
                return bad(format!("grid key `{}` has no values", axis.key));
            }
            if file.grid[..i].iter().any(|a| a.key == axis.key) {
                return bad(format!("grid key `{}` is given twice", axis.key));
            }
            combos = combos
                .into_iter()
                .flat_map(|c| {
                    axis.values.iter().map(move |v| {
                        let mut c = c.clone();
                        c.push((axis.key.clone(), v.clone()));
                        c
                    })
                })
                .collect();
        }
        for set in combos {
            let name = set.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(", ");
            candidates.push(Candidate { name, set });
        }
        if candidates.is_empty() {
            return bad("no candidate: give a [[candidate]] or a [[grid]]".into());
        }
        for (i, c) in candidates.iter().enumerate() {
            if c.name == BASE_CANDIDATE {
                return bad(format!("the name `{BASE_CANDIDATE}` is the base configuration's"));
            }
            if candidates[..i].iter().any(|d| d.name == c.name) {
                return bad(format!("candidate name `{}` is given twice", c.name));
            }
        }
        Ok(Space { loss: file.loss, candidates })
    }

    /// Names and configurations of every candidate, the base first
    /// ([`BASE_CANDIDATE`]): each overlay's keys set onto `base` in order with
    /// [`Config::set`] (its checks, its errors naming the key).
    pub fn configs(&self, base: &Config) -> Result<Vec<(String, Config)>, CvError> {
        let mut out = vec![(BASE_CANDIDATE.to_string(), base.clone())];
        for c in &self.candidates {
            let mut cfg = base.clone();
            for (k, v) in &c.set {
                cfg.set(k, v.clone())
                    .map_err(|source| CvError::Candidate { candidate: c.name.clone(), source })?;
            }
            out.push((c.name.clone(), cfg));
        }
        Ok(out)
    }
}

/// Every candidate's loss on every recording: `loss[c][r]` = (2D, 3D).
#[derive(Debug, Clone, PartialEq)]
pub struct LossTable {
    /// Candidate names, the base first.
    pub candidates: Vec<String>,
    /// Recording names.
    pub recordings: Vec<String>,
    /// Per candidate, per recording: the 2D and the 3D loss, m.
    pub loss: Vec<Vec<[f64; 2]>>,
}

/// One fold's outcome.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FoldResult {
    /// The fold's recordings (indices into [`LossTable::recordings`]).
    pub recordings: Vec<usize>,
    /// The candidate chosen on the other folds (index into
    /// [`LossTable::candidates`]).
    pub chosen: usize,
    /// Its mean selecting loss over the other folds' recordings, m.
    pub training_loss: f64,
    /// Its mean loss over this fold's recordings (2D, 3D), m: the fold's score.
    pub score: [f64; 2],
}

/// The outcome of [`cross_validate`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CvResult {
    /// Folds asked for.
    pub folds: usize,
    /// The selecting loss.
    pub loss: Loss,
    /// Per fold.
    pub fold_results: Vec<FoldResult>,
    /// Mean of the fold scores (2D, 3D), m.
    pub cv_mean: [f64; 2],
    /// Per recording, its loss under the candidate chosen without its fold
    /// (2D, 3D), m.
    pub held_out: Vec<[f64; 2]>,
    /// Per candidate, its mean loss over all recordings (2D, 3D), m.
    pub in_sample: Vec<[f64; 2]>,
    /// The candidate with the lowest in-sample selecting loss (ties: the first).
    pub best_in_sample: usize,
}

fn mean2<'a>(v: impl Iterator<Item = &'a [f64; 2]>) -> [f64; 2] {
    let (s, n) = v.fold(([0.0, 0.0], 0usize), |(s, n), x| ([s[0] + x[0], s[1] + x[1]], n + 1));
    if n == 0 { [f64::NAN, f64::NAN] } else { [s[0] / n as f64, s[1] / n as f64] }
}

/// A loss that orders: NaN (a diverged run) is worse than any number.
fn order_key(x: f64) -> f64 {
    if x.is_nan() { f64::INFINITY } else { x }
}

/// The index of the lowest value, the first of equals.
fn argmin(v: impl Iterator<Item = f64>) -> Option<(usize, f64)> {
    v.enumerate().fold(None, |best, (i, x)| match best {
        Some((_, b)) if order_key(x) >= order_key(b) => best,
        _ => Some((i, x)),
    })
}

/// Cross-validate: `folds[r]` is the fold of recording `r` (as from
/// [`assign_folds`]); each fold is scored with the candidate of the lowest
/// mean `loss` over the recordings of the other folds.
pub fn cross_validate(table: &LossTable, folds: &[usize], loss: Loss) -> Result<CvResult, CvError> {
    let n = table.recordings.len();
    let bad = |m: String| Err(CvError::Table(m));
    if table.candidates.is_empty() || table.loss.len() != table.candidates.len() {
        return bad(format!("{} candidates, {} loss rows", table.candidates.len(), table.loss.len()));
    }
    if let Some(row) = table.loss.iter().find(|row| row.len() != n) {
        return bad(format!("a loss row of {} recordings, {n} named", row.len()));
    }
    if folds.len() != n {
        return bad(format!("{} fold indices for {n} recordings", folds.len()));
    }
    let k = folds.iter().max().map_or(0, |m| m + 1);
    if k < 2 || (0..k).any(|f| !folds.contains(&f)) {
        return Err(CvError::Folds { folds: k, recordings: n });
    }
    let li = loss.index();
    let mut fold_results = Vec::with_capacity(k);
    let mut held_out = vec![[f64::NAN; 2]; n];
    for f in 0..k {
        let test: Vec<usize> = (0..n).filter(|&r| folds[r] == f).collect();
        let train: Vec<usize> = (0..n).filter(|&r| folds[r] != f).collect();
        let (chosen, training_loss) =
            argmin(table.loss.iter().map(|row| mean2(train.iter().map(|&r| &row[r]))[li]))
                .ok_or_else(|| CvError::Table("no candidate".into()))?;
        let row = &table.loss[chosen];
        for &r in &test {
            held_out[r] = row[r];
        }
        let score = mean2(test.iter().map(|&r| &row[r]));
        fold_results.push(FoldResult { recordings: test, chosen, training_loss, score });
    }
    let cv_mean = mean2(fold_results.iter().map(|f| &f.score));
    let in_sample: Vec<[f64; 2]> = table.loss.iter().map(|row| mean2(row.iter())).collect();
    let (best_in_sample, _) =
        argmin(in_sample.iter().map(|m| m[li])).ok_or_else(|| CvError::Table("no candidate".into()))?;
    Ok(CvResult { folds: k, loss, fold_results, cv_mean, held_out, in_sample, best_in_sample })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("rec{i:02}")).collect()
    }

    fn table(loss: Vec<Vec<f64>>) -> LossTable {
        let n = loss[0].len();
        LossTable {
            candidates: (0..loss.len()).map(|c| format!("c{c}")).collect(),
            recordings: names(n),
            loss: loss.into_iter().map(|row| row.into_iter().map(|x| [x, 2.0 * x]).collect()).collect(),
        }
    }

    #[test]
    fn folds_are_balanced_seeded_and_independent_of_order() {
        let n = names(42);
        let f = assign_folds(&n, 5, DEFAULT_FOLD_SEED).unwrap();
        let sizes: Vec<usize> = (0..5).map(|k| f.iter().filter(|&&x| x == k).count()).collect();
        assert_eq!(sizes, vec![9, 9, 8, 8, 8]);
        assert_eq!(f, assign_folds(&n, 5, DEFAULT_FOLD_SEED).unwrap());
        assert_ne!(f, assign_folds(&n, 5, 19).unwrap(), "another seed, other folds");
        let mut rev = n.clone();
        rev.reverse();
        let fr = assign_folds(&rev, 5, DEFAULT_FOLD_SEED).unwrap();
        for (i, name) in n.iter().enumerate() {
            let j = rev.iter().position(|x| x == name).unwrap();
            assert_eq!(f[i], fr[j], "{name}");
        }
        // a shuffle, not the sorted order dealt out
        let dealt: Vec<usize> = (0..42).map(|i| i % 5).collect();
        assert_ne!(f, dealt);
        // the assignment is part of the documented behaviour: pinned (a change of
        // the generator or of the dealing shows here)
        assert_eq!(assign_folds(&names(6), 3, DEFAULT_FOLD_SEED).unwrap(), vec![0, 1, 1, 2, 2, 0]);
    }

    #[test]
    fn fold_counts_outside_two_to_n_are_refused() {
        let n = names(4);
        for k in [0, 1, 5] {
            let e = assign_folds(&n, k, 1).unwrap_err().to_string();
            assert!(e.contains(&format!("{k} folds")) && e.contains("4 recordings"), "{e}");
        }
        assert!(assign_folds(&n, 4, 1).is_ok());
    }

    #[test]
    fn a_fold_never_chooses_on_itself() {
        // 6 recordings in 3 folds {0,1}, {2,3}, {4,5}. Candidate 1 is superb on
        // fold 0's recordings and poor elsewhere; candidate 2 is superb on
        // fold 1's. A selection that sees its own fold would pick them there.
        let folds = [0, 0, 1, 1, 2, 2];
        let t = table(vec![
            vec![0.10, 0.10, 0.10, 0.10, 0.10, 0.10],
            vec![0.00, 0.00, 0.20, 0.20, 0.20, 0.20],
            vec![0.20, 0.20, 0.00, 0.00, 0.20, 0.20],
        ]);
        let r = cross_validate(&t, &folds, Loss::TwoD).unwrap();
        assert_eq!(r.fold_results.iter().map(|f| f.chosen).collect::<Vec<_>>(), vec![0, 0, 0]);
        for f in &r.fold_results {
            assert!((f.score[0] - 0.10).abs() < 1e-12 && (f.score[1] - 0.20).abs() < 1e-12);
            assert!((f.training_loss - 0.10).abs() < 1e-12);
        }
        // in-sample, candidate 1 (0.1333) and 2 lose to 0 (0.10) as well
        assert_eq!(r.best_in_sample, 0);
        // but where the candidate is good on the other folds, it is chosen
        let t =
            table(vec![vec![0.10, 0.10, 0.10, 0.10, 0.10, 0.10], vec![0.30, 0.30, 0.05, 0.05, 0.05, 0.05]]);
        let r = cross_validate(&t, &folds, Loss::TwoD).unwrap();
        assert_eq!(r.fold_results.iter().map(|f| f.chosen).collect::<Vec<_>>(), vec![1, 0, 0]);
        assert_eq!(r.fold_results[0].recordings, vec![0, 1]);
        assert!((r.fold_results[0].score[0] - 0.30).abs() < 1e-12, "scored on its own fold");
        assert!((r.fold_results[1].training_loss - 0.10).abs() < 1e-12);
        // the cross-validated mean is the mean of the fold scores
        assert!((r.cv_mean[0] - (0.30 + 0.10 + 0.10) / 3.0).abs() < 1e-12);
        assert_eq!(r.held_out[0], [0.30, 0.60]);
        assert_eq!(r.held_out[2], [0.10, 0.20]);
        assert!((r.in_sample[1][0] - (0.6 + 0.2) / 6.0).abs() < 1e-12);
        assert_eq!(r.best_in_sample, 0);
    }

    #[test]
    fn selection_matches_brute_force_and_ties_go_to_the_first() {
        // a pseudo-random table, the choice recomputed by hand
        let mut rng = crate::sim::rng::Rng::new(7, 1);
        let (nc, nr) = (5, 11);
        let loss: Vec<Vec<f64>> = (0..nc).map(|_| (0..nr).map(|_| rng.uniform()).collect()).collect();
        let t = table(loss.clone());
        let folds = assign_folds(&t.recordings, 4, 3).unwrap();
        for sel in [Loss::TwoD, Loss::ThreeD] {
            let r = cross_validate(&t, &folds, sel).unwrap();
            for (f, fr) in r.fold_results.iter().enumerate() {
                let train: Vec<usize> = (0..nr).filter(|&i| folds[i] != f).collect();
                let m = |c: usize| train.iter().map(|&i| loss[c][i]).sum::<f64>() / train.len() as f64;
                let best = (0..nc).min_by(|&a, &b| m(a).total_cmp(&m(b))).unwrap();
                assert_eq!(fr.chosen, best, "fold {f}");
                assert!(fr.recordings.iter().all(|&i| folds[i] == f));
            }
        }
        // equal candidates: the first declared wins, in the folds and in-sample
        let t = table(vec![vec![0.2, 0.1, 0.3], vec![0.2, 0.1, 0.3], vec![0.3, 0.1, 0.3]]);
        let r = cross_validate(&t, &[0, 1, 1], Loss::TwoD).unwrap();
        assert_eq!(r.fold_results[1].chosen, 0);
        assert_eq!(r.best_in_sample, 0);
        // a diverged candidate (NaN) is never chosen
        let t = table(vec![vec![0.2, 0.2, 0.2], vec![f64::NAN, 0.0, 0.0]]);
        let r = cross_validate(&t, &[0, 1, 2], Loss::TwoD).unwrap();
        assert_eq!(r.fold_results[1].chosen, 0);
        assert_eq!(r.fold_results[0].chosen, 1);
    }

    #[test]
    fn the_3d_loss_selects_on_the_3d_column() {
        let mut t = table(vec![vec![0.1, 0.1, 0.1, 0.1], vec![0.2, 0.2, 0.2, 0.2]]);
        for row in &mut t.loss[1] {
            row[1] = 0.05; // worse in 2D, better in 3D
        }
        let folds = [0, 0, 1, 1];
        assert_eq!(cross_validate(&t, &folds, Loss::TwoD).unwrap().fold_results[0].chosen, 0);
        let r = cross_validate(&t, &folds, Loss::ThreeD).unwrap();
        assert_eq!(r.fold_results[0].chosen, 1);
        assert_eq!(r.best_in_sample, 1);
    }

    #[test]
    fn malformed_tables_are_refused() {
        let t = table(vec![vec![0.1, 0.1, 0.1]]);
        assert!(cross_validate(&t, &[0, 1], Loss::TwoD).is_err());
        assert!(cross_validate(&t, &[0, 0, 0], Loss::TwoD).is_err());
        assert!(cross_validate(&t, &[0, 2, 2], Loss::TwoD).is_err(), "an empty fold");
        let mut t2 = t.clone();
        t2.loss[0].pop();
        assert!(cross_validate(&t2, &[0, 1, 1], Loss::TwoD).is_err());
    }

    #[test]
    fn spaces_parse_candidates_then_the_grid() {
        let s = Space::from_toml(
            r#"
            loss = "3d"
            [[candidate]]
            name = "low"
            set = { "eskf.filter.zupt_sigma" = 0.005, detector = { adaptive = { factor = 2.5 } } }
            [[grid]]
            key = "detector.foot.acc_limit_g"
            values = [0.04, 0.06]
            [[grid]]
            key = "eskf.filter.acc_noise"
            values = [0.3, 0.7]
            "#,
        )
        .unwrap();
        assert_eq!(s.loss, Loss::ThreeD);
        let names: Vec<&str> = s.candidates.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "low",
                "detector.foot.acc_limit_g=0.04, eskf.filter.acc_noise=0.3",
                "detector.foot.acc_limit_g=0.04, eskf.filter.acc_noise=0.7",
                "detector.foot.acc_limit_g=0.06, eskf.filter.acc_noise=0.3",
                "detector.foot.acc_limit_g=0.06, eskf.filter.acc_noise=0.7",
            ]
        );
        let keys: Vec<&str> = s.candidates[0].set.iter().map(|(k, _)| k.as_str()).collect();
        assert!(keys.contains(&"eskf.filter.zupt_sigma") && keys.contains(&"detector.adaptive.factor"));
        let cfgs = s.configs(&Config::default()).unwrap();
        assert_eq!(cfgs.len(), 6);
        assert_eq!(cfgs[0], (BASE_CANDIDATE.to_string(), Config::default()));
        assert_eq!(cfgs[1].1.detector.adaptive.factor, 2.5);
        assert_eq!(cfgs[1].1.eskf.filter.zupt_sigma, 0.005);
        assert_eq!(cfgs[4].1.detector.foot.acc_limit_g, 0.06);
        assert_eq!(cfgs[4].1.eskf.filter.acc_noise, 0.3);
        // the overlay goes onto the base given, not onto the defaults
        let mut base = Config::default();
        base.eskf.filter.gyr_noise = 0.02;
        assert!(s.configs(&base).unwrap().iter().all(|(_, c)| c.eskf.filter.gyr_noise == 0.02));
    }

    #[test]
    fn bad_spaces_name_what_is_wrong() {
        let err = |text: &str| Space::from_toml(text).unwrap_err().to_string();
        assert!(err("").contains("no candidate"));
        assert!(err("los = \"2d\"").contains("los"));
        assert!(err("loss = \"4d\"").contains("4d"));
        assert!(err("[[grid]]\nkey = \"a.b\"\nvalues = []").contains("`a.b` has no values"));
        assert!(
            err("[[grid]]\nkey = \"a\"\nvalues = [1]\n[[grid]]\nkey = \"a\"\nvalues = [2]")
                .contains("given twice")
        );
        assert!(err("[[candidate]]\nname = \"x\"\nset = {}").contains("`x` sets no key"));
        assert!(err("[[candidate]]\nname = \"default\"\nset = { mode = \"zupt\" }").contains("base"));
        assert!(
            err("[[candidate]]\nname = \"x\"\nset = { mode = \"zupt\" }\n[[candidate]]\nname = \"x\"\nset = { mode = \"uog\" }")
                .contains("`x` is given twice")
        );
        assert!(err("[[candidate]]\nset = { mode = \"zupt\" }").contains("name"));
        // keys are checked against the configuration, naming candidate and key
        let s =
            Space::from_toml("[[candidate]]\nname = \"typo\"\nset = { \"detector.foot.acc_limt_g\" = 0.1 }")
                .unwrap();
        let e = s.configs(&Config::default()).unwrap_err().to_string();
        assert!(e.contains("`typo`") && e.contains("detector.foot.acc_limt_g"), "{e}");
        let s = Space::from_toml("[[grid]]\nkey = \"eskf.filter.zupt_sigma\"\nvalues = [-1.0]").unwrap();
        let e = s.configs(&Config::default()).unwrap_err().to_string();
        assert!(e.contains("zupt_sigma"), "{e}");
        let s = Space::from_toml("[[grid]]\nkey = \"eskf.filter.zupt_sigma\"\nvalues = [\"x\"]").unwrap();
        assert!(s.configs(&Config::default()).is_err());
    }
}
