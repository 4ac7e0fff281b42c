//! Whole recordings through an engine.

use super::*;

/// Run a whole recording through an engine with the smoother on
/// (`[eskf.smoother] enabled`), collecting the causal and the smoothed outputs
/// (the same samples, in the same order).
pub fn run_all_smoothed<'a>(
    engine: &mut Engine,
    samples: impl IntoIterator<Item = &'a Sample>,
) -> (Vec<Output>, Vec<Output>) {
    run_all_smoothed_with_still(engine, samples.into_iter().map(|s| (s, None)))
}

/// [`run_all_smoothed`] with a still decision per sample given from outside
/// (see [`Engine::step_with_still`]; `None` leaves the sample to the detector).
pub fn run_all_smoothed_with_still<'a>(
    engine: &mut Engine,
    samples: impl IntoIterator<Item = (&'a Sample, Option<bool>)>,
) -> (Vec<Output>, Vec<Output>) {
    let mut out = Vec::new();
    let mut smoothed = Vec::new();
    for (s, still) in samples {
        if let Some(o) = engine.step_with_still(s, still) {
            out.push(o);
        }
        smoothed.extend(std::iter::from_fn(|| engine.pop_smoothed()));
    }
    while let Some(o) = engine.finish() {
        out.push(o);
        smoothed.extend(std::iter::from_fn(|| engine.pop_smoothed()));
    }
    smoothed.extend(std::iter::from_fn(|| engine.pop_smoothed()));
    (out, smoothed)
}

/// Run a whole recording through a fresh engine, collecting every output.
pub fn run_all<'a>(engine: &mut Engine, samples: impl IntoIterator<Item = &'a Sample>) -> Vec<Output> {
    run_all_with_still(engine, samples.into_iter().map(|s| (s, None)))
}

/// [`run_all`] with a still decision per sample given from outside (see
/// [`Engine::step_with_still`]; `None` leaves the sample to the detector).
pub fn run_all_with_still<'a>(
    engine: &mut Engine,
    samples: impl IntoIterator<Item = (&'a Sample, Option<bool>)>,
) -> Vec<Output> {
    let mut out = Vec::new();
    for (s, still) in samples {
        if let Some(o) = engine.step_with_still(s, still) {
            out.push(o);
        }
    }
    while let Some(o) = engine.finish() {
        out.push(o);
    }
    out
}
