//! The TDNN against the committed fixtures (tools/make_tdnn_fixtures.py): outputs
//! of tools/tdnn_reference.py (float64 numpy), MATLAB's layout and preprocessing,
//! bad model files.

#![allow(clippy::unwrap_used, clippy::expect_used)] // a test crate: helpers outside #[test] fns too

use ins_core::tdnn::{Channel, TdnnError, TdnnModel, TdnnSpec, Transfer};
use std::collections::BTreeMap;
use std::io::{Cursor, Read, Write};
use std::sync::Arc;

const TOL: f64 = 1e-5;

fn fixture(name: &str) -> &'static [u8] {
    match name {
        "matlab" => include_bytes!("fixtures/tdnn/matlab.npz"),
        "matlab_io" => include_bytes!("fixtures/tdnn/matlab_io.npz"),
        "small" => include_bytes!("fixtures/tdnn/small.npz"),
        "small_io" => include_bytes!("fixtures/tdnn/small_io.npz"),
        "narx" => include_bytes!("fixtures/tdnn/narx.npz"),
        "narx_io" => include_bytes!("fixtures/tdnn/narx_io.npz"),
        "softmax" => include_bytes!("fixtures/tdnn/softmax.npz"),
        "softmax_io" => include_bytes!("fixtures/tdnn/softmax_io.npz"),
        _ => panic!("no fixture {name}"),
    }
}

fn model(name: &str) -> Arc<TdnnModel> {
    Arc::new(TdnnModel::from_npz(Cursor::new(fixture(name))).unwrap_or_else(|e| panic!("{name}: {e}")))
}

/// (inputs N×C, expected N×K, N) from NAME_io.npz.
fn io(name: &str) -> (Vec<f64>, Vec<f64>, usize) {
    let mut zip = zip::ZipArchive::new(Cursor::new(fixture(&format!("{name}_io")))).unwrap();
    let mut read = |a: &str| {
        let f = zip.by_name(&format!("{a}.npy")).unwrap();
        let npy = npyz::NpyFile::new(f).unwrap();
        let n = npy.shape()[0] as usize;
        (npy.into_vec::<f64>().unwrap(), n)
    };
    let (x, n) = read("inputs");
    let (y, _) = read("expected");
    (x, y, n)
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn check_fixture(name: &str) {
    let m = model(name);
    let (x, want, n) = io(name);
    let c = m.channels().len();
    let k = m.outputs();
    assert_eq!(x.len(), n * c, "{name}: inputs");
    assert_eq!(want.len(), n * k, "{name}: expected");
    let mut st = m.state();
    let streamed: Vec<f64> = x.chunks_exact(c).flat_map(|s| st.push(s).to_vec()).collect();
    let mut batch = vec![0.0; n * k];
    m.predict_batch(&x, &mut batch).unwrap();
    let d_stream = max_abs_diff(&streamed, &want);
    let d_batch = max_abs_diff(&batch, &want);
    let d_sb = max_abs_diff(&streamed, &batch);
    assert!(d_stream < TOL, "{name}: streaming vs numpy float64: {d_stream:e}");
    assert!(d_batch < TOL, "{name}: batch vs numpy float64: {d_batch:e}");
    assert!(d_sb < TOL, "{name}: streaming vs batch: {d_sb:e}");
    // the Rust f64 reference agrees with numpy to rounding
    let r = m.spec().reference_forward(&x);
    assert!(max_abs_diff(&r, &want) < 1e-12, "{name}: Rust f64 reference vs numpy");
}

#[test]
fn matlab_layout_fixture_matches_float64_reference() {
    let m = model("matlab");
    let s = m.spec();
    assert_eq!(s.name, "TDNN_fixture_matlab");
    assert_eq!(s.channels, Channel::THESIS);
    assert_eq!(s.input_delays, (0..=40).collect::<Vec<_>>());
    assert_eq!(s.input_keep, [0, 1, 3, 4, 5], "removeconstantrows dropped gyr_z");
    assert_eq!((s.iw.nrows(), s.iw.ncols()), (15, 41 * 5));
    assert_eq!((s.hidden_transfer, s.output_transfer), (Transfer::Tansig, Transfer::Purelin));
    assert_eq!(m.taps(), 41);
    assert_eq!(m.sample_rate_hz(), 86.0);
    assert!(s.input_map.is_some() && s.output_map.is_some());
    check_fixture("matlab");
}

#[test]
fn matlab_fixture_ignores_the_removed_constant_channel() {
    let m = model("matlab");
    let (mut x, want, n) = io("matlab");
    for t in 0..n {
        x[t * 6 + 2] = 1e3 * (t as f64).sin();
    }
    let mut st = m.state();
    let y: Vec<f64> = x.chunks_exact(6).map(|s| st.push(s)[0]).collect();
    assert!(max_abs_diff(&y, &want) < TOL);
}

#[test]
fn small_fixture_sparse_delays_removed_output_row_fortran_order() {
    let m = model("small");
    assert_eq!(m.outputs(), 3);
    assert_eq!(m.score_index(), 2);
    check_fixture("small");
    let (x, _, _) = io("small");
    let mut st = m.state();
    for s in x.chunks_exact(6) {
        assert_eq!(st.push(s)[1], 0.5, "removed constant output row comes back as its value");
    }
}

#[test]
fn narx_fixture_with_feedback_and_compressed_members() {
    let m = model("narx");
    assert!(m.spec().feedback.is_some());
    check_fixture("narx");
}

#[test]
fn softmax_fixture_float32_weights_derived_channels() {
    let m = model("softmax");
    assert!(m.is_classifier());
    assert_eq!(m.channels(), [Channel::GyrNorm, Channel::AccNorm, Channel::AccDev, Channel::GyrAbsMax]);
    check_fixture("softmax");
    let (x, _, _) = io("softmax");
    let mut st = m.state();
    for s in x.chunks_exact(4) {
        let p = st.push(s);
        assert!((p[0] + p[1] - 1.0).abs() < 1e-12);
    }
}

#[test]
fn save_npz_round_trips() {
    for name in ["matlab", "small", "narx", "softmax"] {
        let m = model(name);
        let mut buf = Cursor::new(Vec::new());
        m.save_npz(&mut buf).unwrap();
        let back = TdnnModel::from_npz(Cursor::new(buf.into_inner())).unwrap();
        assert_eq!(back.spec(), m.spec(), "{name}");
    }
}

#[test]
fn reset_replays_identically() {
    let m = model("matlab");
    let (x, _, _) = io("matlab");
    let mut st = m.state();
    let a: Vec<f64> = x.chunks_exact(6).map(|s| st.push(s)[0]).collect();
    st.reset();
    let b: Vec<f64> = x.chunks_exact(6).map(|s| st.push(s)[0]).collect();
    assert_eq!(a, b);
}

#[test]
fn batch_rejects_wrong_lengths() {
    let m = model("matlab");
    let mut out = vec![0.0; 2];
    assert!(matches!(m.predict_batch(&[0.0; 13], &mut out), Err(TdnnError::Length { .. })));
    assert!(matches!(m.predict_batch(&[0.0; 12], &mut [0.0; 3]), Err(TdnnError::Length { .. })));
    m.predict_batch(&[0.0; 12], &mut out).unwrap();
    m.predict_batch(&[], &mut []).unwrap();
}

// ---- bad files -------------------------------------------------------------

/// Members of an npz, by file name.
fn members(bytes: &[u8]) -> BTreeMap<String, Vec<u8>> {
    let mut zip = zip::ZipArchive::new(Cursor::new(bytes)).unwrap();
    let names: Vec<String> = zip.file_names().map(str::to_string).collect();
    names
        .into_iter()
        .map(|n| {
            let mut v = vec![];
            zip.by_name(&n).unwrap().read_to_end(&mut v).unwrap();
            (n, v)
        })
        .collect()
}

fn pack(m: &BTreeMap<String, Vec<u8>>) -> Vec<u8> {
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    for (n, v) in m {
        zip.start_file(
            n.as_str(),
            zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored),
        )
        .unwrap();
        zip.write_all(v).unwrap();
    }
    zip.finish().unwrap().into_inner()
}

fn npy_f64(shape: &[u64], v: &[f64]) -> Vec<u8> {
    use npyz::WriterBuilder;
    let mut buf = vec![];
    let mut w = npyz::WriteOptions::new().default_dtype().shape(shape).writer(&mut buf).begin_nd().unwrap();
    w.extend(v.iter().copied()).unwrap();
    w.finish().unwrap();
    buf
}

fn npy_str(shape: &[u64], v: &[&str]) -> Vec<u8> {
    use npyz::WriterBuilder;
    let mut buf = vec![];
    let ts: npyz::TypeStr = "<U16".parse().unwrap();
    let mut w = npyz::WriteOptions::<str>::new()
        .dtype(npyz::DType::Plain(ts))
        .shape(shape)
        .writer(&mut buf)
        .begin_nd()
        .unwrap();
    for s in v {
        w.push(*s).unwrap();
    }
    w.finish().unwrap();
    buf
}

fn load_modified(f: impl FnOnce(&mut BTreeMap<String, Vec<u8>>)) -> Result<TdnnModel, TdnnError> {
    let mut m = members(fixture("matlab"));
    f(&mut m);
    TdnnModel::from_npz(Cursor::new(pack(&m)))
}

fn err_text(r: Result<TdnnModel, TdnnError>) -> String {
    match r {
        Ok(_) => panic!("bad model file accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn wrong_iw_shape_names_the_array_and_both_shapes() {
    let e = err_text(load_modified(|m| {
        m.insert("IW.npy".into(), npy_f64(&[15, 246], &vec![0.1; 15 * 246]));
    }));
    assert_eq!(e, "IW: expected shape (15, 205), found (15, 246)");
    let e = err_text(load_modified(|m| {
        m.insert("b1.npy".into(), npy_f64(&[15, 1], &[0.0; 15]));
    }));
    assert_eq!(e, "b1: expected shape (n,), found (15, 1)");
    let e = err_text(load_modified(|m| {
        m.insert("LW.npy".into(), npy_f64(&[1, 14], &[0.0; 14]));
    }));
    assert_eq!(e, "LW: expected shape (1, 15), found (1, 14)");
    let e = err_text(load_modified(|m| {
        m.insert("in_xmin.npy".into(), npy_f64(&[6], &[0.0; 6]));
    }));
    assert_eq!(e, "in_xmin: expected shape (5,), found (6,)");
}

#[test]
fn nan_and_inf_weights_are_rejected() {
    let e = err_text(load_modified(|m| {
        let mut w = vec![0.1; 15 * 205];
        w[3 * 205 + 7] = f64::NAN;
        m.insert("IW.npy".into(), npy_f64(&[15, 205], &w));
    }));
    assert_eq!(e, format!("IW: non-finite value NaN at flat index {}", 3 * 205 + 7));
    let e = err_text(load_modified(|m| {
        m.insert("b2.npy".into(), npy_f64(&[1], &[f64::INFINITY]));
    }));
    assert_eq!(e, "b2: non-finite value inf at flat index 0");
    let e = err_text(load_modified(|m| {
        m.insert("sample_rate_hz.npy".into(), npy_f64(&[], &[f64::NAN]));
    }));
    assert!(e.starts_with("sample_rate_hz: must be a positive rate"), "{e}");
}

#[test]
fn missing_arrays_are_named() {
    for a in ["IW", "b1", "LW", "b2", "sample_rate_hz"] {
        let e = err_text(load_modified(|m| {
            m.remove(&format!("{a}.npy"));
        }));
        assert_eq!(e, format!("{a}: required array missing from the model file"));
    }
    let e = err_text(load_modified(|m| {
        m.remove("in_xmax.npy");
    }));
    assert_eq!(e, "in_xmax: required array missing from the model file");
}

#[test]
fn bad_names_are_rejected() {
    let e = err_text(load_modified(|m| {
        m.insert("transfer1.npy".into(), npy_str(&[], &["tanh"]));
    }));
    assert!(e.starts_with("transfer1: unknown transfer function `tanh`"), "{e}");
    let e = err_text(load_modified(|m| {
        m.insert(
            "channels.npy".into(),
            npy_str(&[6], &["gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "accz"]),
        );
    }));
    assert!(e.starts_with("channels: unknown channel `accz`"), "{e}");
    let e = err_text(load_modified(|m| {
        let v = m.remove("IW.npy").unwrap();
        m.insert("iw.npy".into(), v);
    }));
    assert!(e.starts_with("iw.npy: unknown array"), "{e}");
    let e = err_text(load_modified(|m| {
        m.insert("transfer1.npy".into(), npy_f64(&[], &[1.0]));
    }));
    assert_eq!(e, "transfer1: expected dtype string (numpy str or bytes), found a float type");
    let e = err_text(load_modified(|m| {
        m.insert("format.npy".into(), npy_str(&[], &["ins-tdnn/9"]));
    }));
    assert_eq!(e, "format: `ins-tdnn/9` is not `ins-tdnn/1`");
}

#[test]
fn channel_names_must_match_iw_columns() {
    // 4 channels and no in_keep: IW must have 41·4 columns, it has 41·5
    let e = err_text(load_modified(|m| {
        m.insert("channels.npy".into(), npy_str(&[4], &["gyr_x", "gyr_y", "acc_x", "acc_y"]));
        m.remove("in_keep.npy");
    }));
    assert_eq!(e, "in_xmin: expected shape (4,), found (5,)");
    // with in_keep pointing past the channels
    let e = err_text(load_modified(|m| {
        m.insert("channels.npy".into(), npy_str(&[4], &["gyr_x", "gyr_y", "acc_x", "acc_y"]));
    }));
    assert_eq!(e, "in_keep: value 4 outside 0..=3");
    // without preprocessing the IW columns must be 41 delays × 4 channels
    let e = err_text(load_modified(|m| {
        m.insert("channels.npy".into(), npy_str(&[4], &["gyr_x", "gyr_y", "acc_x", "acc_y"]));
        for a in ["in_keep", "in_xmin", "in_xmax", "in_ymin", "in_ymax"] {
            m.remove(&format!("{a}.npy"));
        }
    }));
    assert_eq!(e, "IW: expected shape (15, 164), found (15, 205)");
}

#[test]
fn not_a_zip_and_corrupt_members() {
    assert!(matches!(TdnnModel::from_npz(Cursor::new(b"not a zip".to_vec())), Err(TdnnError::Archive(_))));
    let e = err_text(load_modified(|m| {
        m.insert("b1.npy".into(), b"\x93NUMPY garbage".to_vec());
    }));
    assert!(e.starts_with("b1: cannot read"), "{e}");
}

#[test]
fn spec_validation_names_arrays() {
    let base = model("matlab").spec().clone();
    let mut s: TdnnSpec = base.clone();
    s.input_delays = vec![0, 2, 1];
    assert!(
        TdnnModel::new(s).unwrap_err().to_string().starts_with("input_delays: must be strictly increasing")
    );
    let mut s = base.clone();
    s.hidden_transfer = Transfer::Softmax;
    assert!(TdnnModel::new(s).unwrap_err().to_string().starts_with("transfer1: softmax"));
    let mut s = base.clone();
    s.output_transfer = Transfer::Softmax;
    assert!(TdnnModel::new(s).unwrap_err().to_string().starts_with("transfer2: softmax needs"));
    let mut s = base;
    s.channels[1] = Channel::GyrX;
    assert_eq!(TdnnModel::new(s).unwrap_err().to_string(), "channels: `gyr_x` listed twice");
}

#[test]
fn shipped_models_batch_equals_stream_and_reference() {
    // the committed models over several FFT rounds (432 samples each), inputs
    // sweeping each channel's training range and a little beyond
    for name in ["default.npz", "sim-handheld.npz"] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models").join(name);
        let m = Arc::new(TdnnModel::from_npz(std::fs::File::open(&path).unwrap()).unwrap());
        let (c, k, n) = (m.channels().len(), m.outputs(), 2000);
        let range = |i: usize| match &m.spec().input_map {
            Some(map) => (map.xmin[i], map.xmax[i]),
            None => (-1.0, 1.0),
        };
        let x: Vec<f64> = (0..n * c)
            .map(|j| {
                let (t, i) = ((j / c) as f64, j % c);
                let (lo, hi) = range(i);
                let s = (0.05 * t * (1.0 + i as f64 * 0.37)).sin() * 0.6 + (0.31 * t + i as f64).cos() * 0.5;
                0.5 * (lo + hi) + 0.5 * (hi - lo) * s
            })
            .collect();
        let mut st = m.state();
        let streamed: Vec<f64> = x.chunks_exact(c).flat_map(|s| st.push(s).to_vec()).collect();
        let mut batch = vec![0.0; n * k];
        m.predict_batch(&x, &mut batch).unwrap();
        let r = m.spec().reference_forward(&x);
        let (d_sr, d_br) = (max_abs_diff(&streamed, &r), max_abs_diff(&batch, &r));
        assert!(d_sr < TOL && d_br < TOL, "{name}: stream {d_sr:e}, batch {d_br:e} vs f64 reference");
    }
}
