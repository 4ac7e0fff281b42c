//! The `.npz` model file (`docs/model-format.md`): reading with full validation,
//! and writing.

use super::spec::{Channel, ConstantRows, Feedback, MapMinMax, TdnnSpec, Transfer};
use super::{TdnnError, TdnnModel, shape_str};
use nalgebra::{DMatrix, DVector};
use npyz::{DType, NpyFile, Order, TypeChar, TypeStr, WriterBuilder};
use std::io::{Read, Seek, Write};

/// Value of the optional `format` array.
pub const FORMAT: &str = "ins-tdnn/1";

/// Largest array accepted, in elements (a 4096-tap, 64-channel, 64-hidden net fits).
const MAX_ELEMENTS: u64 = 1 << 24;

/// Every array name the format defines.
const KNOWN: &[&str] = &[
    "format",
    "name",
    "channels",
    "sample_rate_hz",
    "input_delays",
    "in_keep",
    "in_xmin",
    "in_xmax",
    "in_ymin",
    "in_ymax",
    "IW",
    "b1",
    "transfer1",
    "LW",
    "b2",
    "transfer2",
    "out_xmin",
    "out_xmax",
    "out_ymin",
    "out_ymax",
    "out_keep",
    "out_const",
    "feedback_delays",
    "FW",
    "fb_xmin",
    "fb_xmax",
    "fb_ymin",
    "fb_ymax",
    "score_output",
];

enum Data {
    Float(Vec<f64>),
    Int(Vec<i64>),
    Str(Vec<String>),
}

struct Array {
    name: &'static str,
    shape: Vec<u64>,
    order: Order,
    data: Data,
}

impl Array {
    fn shape_err(&self, expected: String) -> TdnnError {
        TdnnError::Shape { array: self.name, expected, found: shape_str(&self.shape) }
    }

    fn dtype_err(&self, expected: &'static str) -> TdnnError {
        let found = match &self.data {
            Data::Float(_) => "a float type",
            Data::Int(_) => "an integer type",
            Data::Str(_) => "a string type",
        };
        TdnnError::Dtype { array: self.name, expected, found: found.to_string() }
    }

    fn is_scalar(&self) -> bool {
        self.shape.is_empty() || self.shape == [1]
    }

    fn floats(self) -> Result<Vec<f64>, TdnnError> {
        match self.data {
            Data::Float(v) => Ok(v),
            _ => Err(self.dtype_err("float (f4 or f8)")),
        }
    }

    fn float_scalar(self) -> Result<f64, TdnnError> {
        if !self.is_scalar() {
            return Err(self.shape_err("()".into()));
        }
        Ok(self.floats()?[0])
    }

    fn float_vec(self, len: Option<usize>) -> Result<Vec<f64>, TdnnError> {
        match (self.shape.as_slice(), len) {
            ([n], Some(l)) if *n as usize == l => {}
            ([_], None) => {}
            _ => return Err(self.shape_err(len.map_or("(n,)".into(), |l| format!("({l},)")))),
        }
        self.floats()
    }

    /// A 2-D float array in row-major order.
    fn matrix(self, rows: Option<usize>, cols: Option<usize>) -> Result<DMatrix<f64>, TdnnError> {
        let ok = match self.shape.as_slice() {
            [r, c] => rows.is_none_or(|x| x as u64 == *r) && cols.is_none_or(|x| x as u64 == *c),
            _ => false,
        };
        if !ok {
            let d = |x: Option<usize>, n: &str| x.map_or(n.to_string(), |x| x.to_string());
            return Err(self.shape_err(format!("({}, {})", d(rows, "rows"), d(cols, "cols"))));
        }
        let (r, c) = (self.shape[0] as usize, self.shape[1] as usize);
        let fortran = self.order == Order::Fortran;
        let v = self.floats()?;
        Ok(if fortran { DMatrix::from_column_slice(r, c, &v) } else { DMatrix::from_row_slice(r, c, &v) })
    }

    fn ints(self) -> Result<Vec<i64>, TdnnError> {
        match self.data {
            Data::Int(v) => Ok(v),
            _ => Err(self.dtype_err("integer")),
        }
    }

    fn index_vec(self) -> Result<Vec<usize>, TdnnError> {
        if self.shape.len() != 1 {
            return Err(self.shape_err("(n,)".into()));
        }
        let name = self.name;
        let v = self.ints()?;
        v.iter()
            .map(|&x| {
                usize::try_from(x)
                    .map_err(|_| TdnnError::Invalid { array: name, reason: format!("negative value {x}") })
            })
            .collect()
    }

    fn index_scalar(self) -> Result<usize, TdnnError> {
        if !self.is_scalar() {
            return Err(self.shape_err("()".into()));
        }
        Ok(self.index_vec_any()?[0])
    }

    fn index_vec_any(self) -> Result<Vec<usize>, TdnnError> {
        let name = self.name;
        self.ints()?
            .into_iter()
            .map(|x| {
                usize::try_from(x)
                    .map_err(|_| TdnnError::Invalid { array: name, reason: format!("negative value {x}") })
            })
            .collect()
    }

    fn strings(self) -> Result<Vec<String>, TdnnError> {
        match self.data {
            Data::Str(v) => Ok(v),
            _ => Err(self.dtype_err("string (numpy str or bytes)")),
        }
    }

    fn string_scalar(self) -> Result<String, TdnnError> {
        if !self.is_scalar() {
            return Err(self.shape_err("()".into()));
        }
        Ok(self.strings()?.swap_remove(0))
    }
}

struct Reader<R: Read + Seek> {
    zip: zip::ZipArchive<R>,
}

fn read_err(array: &str, e: impl std::fmt::Display) -> TdnnError {
    TdnnError::Read { array: array.to_string(), reason: e.to_string() }
}

fn int_vec<T: npyz::Deserialize + TryInto<i64> + Copy>(
    f: NpyFile<impl Read>,
    name: &str,
) -> Result<Vec<i64>, TdnnError> {
    let v = f.into_vec::<T>().map_err(|e| read_err(name, e))?;
    v.into_iter().map(|x| x.try_into().map_err(|_| read_err(name, "integer out of range"))).collect()
}

impl<R: Read + Seek> Reader<R> {
    fn read(&mut self, name: &'static str) -> Result<Option<Array>, TdnnError> {
        let file = match self.zip.by_name(&format!("{name}.npy")) {
            Ok(f) => f,
            Err(zip::result::ZipError::FileNotFound) => return Ok(None),
            Err(e) => return Err(read_err(name, e)),
        };
        let npy = NpyFile::new(file).map_err(|e| read_err(name, e))?;
        let shape = npy.shape().to_vec();
        let len = shape.iter().try_fold(1u64, |a, &d| a.checked_mul(d)).unwrap_or(u64::MAX);
        if len > MAX_ELEMENTS {
            return Err(TdnnError::TooLarge { array: name.to_string(), len, limit: MAX_ELEMENTS });
        }
        if len == 0 {
            return Err(TdnnError::Invalid {
                array: name,
                reason: format!("empty array, shape {}", shape_str(&shape)),
            });
        }
        let order = npy.order();
        let ts: TypeStr = match npy.dtype() {
            DType::Plain(ts) => ts,
            other => {
                return Err(TdnnError::Dtype {
                    array: name,
                    expected: "a plain numpy dtype",
                    found: other.descr(),
                });
            }
        };
        let size = ts.size_field();
        let data = match (ts.type_char(), size) {
            (TypeChar::Float, 8) => Data::Float(npy.into_vec::<f64>().map_err(|e| read_err(name, e))?),
            (TypeChar::Float, 4) => Data::Float(
                npy.into_vec::<f32>().map_err(|e| read_err(name, e))?.into_iter().map(f64::from).collect(),
            ),
            (TypeChar::Int, 1) => Data::Int(int_vec::<i8>(npy, name)?),
            (TypeChar::Int, 2) => Data::Int(int_vec::<i16>(npy, name)?),
            (TypeChar::Int, 4) => Data::Int(int_vec::<i32>(npy, name)?),
            (TypeChar::Int, 8) => Data::Int(int_vec::<i64>(npy, name)?),
            (TypeChar::Uint, 1) => Data::Int(int_vec::<u8>(npy, name)?),
            (TypeChar::Uint, 2) => Data::Int(int_vec::<u16>(npy, name)?),
            (TypeChar::Uint, 4) => Data::Int(int_vec::<u32>(npy, name)?),
            (TypeChar::Uint, 8) => Data::Int(int_vec::<u64>(npy, name)?),
            (TypeChar::UnicodeStr | TypeChar::ByteStr, _) => {
                Data::Str(npy.into_vec::<String>().map_err(|e| read_err(name, e))?)
            }
            _ => {
                return Err(TdnnError::Dtype {
                    array: name,
                    expected: "float, integer or string",
                    found: ts.to_string(),
                });
            }
        };
        Ok(Some(Array { name, shape, order, data }))
    }

    fn require(&mut self, name: &'static str) -> Result<Array, TdnnError> {
        self.read(name)?.ok_or(TdnnError::Missing(name))
    }

    fn map(&mut self, names: [&'static str; 4], rows: usize) -> Result<Option<MapMinMax>, TdnnError> {
        let xmin = self.read(names[0])?;
        let xmax = self.read(names[1])?;
        let (xmin, xmax) = match (xmin, xmax) {
            (None, None) => {
                for n in &names[2..] {
                    if self.read(n)?.is_some() {
                        return Err(TdnnError::Invalid {
                            array: n,
                            reason: format!("given without {} and {}", names[0], names[1]),
                        });
                    }
                }
                return Ok(None);
            }
            (Some(_), None) => return Err(TdnnError::Missing(names[1])),
            (None, Some(_)) => return Err(TdnnError::Missing(names[0])),
            (Some(a), Some(b)) => (a.float_vec(Some(rows))?, b.float_vec(Some(rows))?),
        };
        let ymin = self.read(names[2])?.map(Array::float_scalar).transpose()?.unwrap_or(-1.0);
        let ymax = self.read(names[3])?.map(Array::float_scalar).transpose()?.unwrap_or(1.0);
        Ok(Some(MapMinMax { xmin, xmax, ymin, ymax }))
    }
}

fn transfer(a: Option<Array>, array: &'static str, default: Transfer) -> Result<Transfer, TdnnError> {
    match a {
        None => Ok(default),
        Some(a) => {
            let s = a.string_scalar()?;
            Transfer::from_name(s.trim()).ok_or(TdnnError::UnknownTransfer { array, name: s })
        }
    }
}

impl TdnnSpec {
    /// Read a model file (see `docs/model-format.md`), checking every array's
    /// presence, dtype and shape; [`TdnnSpec::validate`] is not run here
    /// ([`TdnnModel::from_npz`] runs it).
    pub fn from_npz<R: Read + Seek>(reader: R) -> Result<TdnnSpec, TdnnError> {
        let zip = zip::ZipArchive::new(reader).map_err(|e| TdnnError::Archive(e.to_string()))?;
        for file in zip.file_names() {
            let stem = file.strip_suffix(".npy").unwrap_or(file);
            if !KNOWN.contains(&stem) {
                return Err(TdnnError::UnknownArray { name: file.to_string(), known: KNOWN.join(", ") });
            }
        }
        let mut r = Reader { zip };
        if let Some(f) = r.read("format")? {
            let f = f.string_scalar()?;
            if f != FORMAT {
                return Err(TdnnError::Invalid {
                    array: "format",
                    reason: format!("`{f}` is not `{FORMAT}`"),
                });
            }
        }
        let name = r.read("name")?.map(Array::string_scalar).transpose()?.unwrap_or_default();
        let channels = match r.read("channels")? {
            None => Channel::THESIS.to_vec(),
            Some(a) => {
                if a.shape.len() != 1 {
                    return Err(a.shape_err("(C,)".into()));
                }
                a.strings()?.iter().map(|s| s.trim().parse()).collect::<Result<Vec<Channel>, _>>()?
            }
        };
        let sample_rate_hz = r.require("sample_rate_hz")?.float_scalar()?;
        let input_delays = match r.read("input_delays")? {
            Some(a) => a.index_vec()?,
            None => (0..=40).collect(),
        };
        let input_keep = match r.read("in_keep")? {
            Some(a) => a.index_vec()?,
            None => (0..channels.len()).collect(),
        };
        let cp = input_keep.len();
        let input_map = r.map(["in_xmin", "in_xmax", "in_ymin", "in_ymax"], cp)?;
        let b1 = DVector::from_vec(r.require("b1")?.float_vec(None)?);
        let h = b1.len();
        let iw = r.require("IW")?.matrix(Some(h), Some(input_delays.len() * cp))?;
        let hidden_transfer = transfer(r.read("transfer1")?, "transfer1", Transfer::Tansig)?;
        let b2 = DVector::from_vec(r.require("b2")?.float_vec(None)?);
        let kp = b2.len();
        let lw = r.require("LW")?.matrix(Some(kp), Some(h))?;
        let output_transfer = transfer(r.read("transfer2")?, "transfer2", Transfer::Purelin)?;
        let output_map = r.map(["out_xmin", "out_xmax", "out_ymin", "out_ymax"], kp)?;
        let output_constants = match (r.read("out_keep")?, r.read("out_const")?) {
            (None, None) => None,
            (Some(_), None) => return Err(TdnnError::Missing("out_const")),
            (None, Some(_)) => return Err(TdnnError::Missing("out_keep")),
            (Some(keep), Some(values)) => {
                Some(ConstantRows { keep: keep.index_vec()?, values: values.float_vec(None)? })
            }
        };
        let k = output_constants.as_ref().map_or(kp, |c| c.values.len());
        let feedback = match (r.read("feedback_delays")?, r.read("FW")?) {
            (None, None) => {
                for n in ["fb_xmin", "fb_xmax", "fb_ymin", "fb_ymax"] {
                    if r.read(n)?.is_some() {
                        return Err(TdnnError::Invalid {
                            array: n,
                            reason: "given without feedback_delays".into(),
                        });
                    }
                }
                None
            }
            (Some(_), None) => return Err(TdnnError::Missing("FW")),
            (None, Some(_)) => return Err(TdnnError::Missing("feedback_delays")),
            (Some(d), Some(w)) => {
                let delays = d.index_vec()?;
                let weights = w.matrix(Some(h), Some(delays.len() * k))?;
                let map = r.map(["fb_xmin", "fb_xmax", "fb_ymin", "fb_ymax"], k)?;
                Some(Feedback { delays, weights, map })
            }
        };
        let score_output = r.read("score_output")?.map(Array::index_scalar).transpose()?;
        Ok(TdnnSpec {
            name,
            channels,
            sample_rate_hz,
            input_delays,
            input_keep,
            input_map,
            iw,
            b1,
            hidden_transfer,
            lw,
            b2,
            output_transfer,
            output_map,
            output_constants,
            feedback,
            score_output,
        })
    }

    /// Write the model file (numpy `savez` layout: one stored `NAME.npy` per array,
    /// `f64` floats, `i64` integers, `<U` strings, C order).
    pub fn write_npz<W: Write + Seek>(&self, writer: W) -> Result<(), TdnnError> {
        let mut w = Writer { zip: zip::ZipWriter::new(writer) };
        w.strs("format", &[], &[FORMAT])?;
        w.strs("name", &[], &[self.name.as_str()])?;
        let ch: Vec<&str> = self.channels.iter().map(|c| c.name()).collect();
        w.strs("channels", &[ch.len() as u64], &ch)?;
        w.floats("sample_rate_hz", &[], &[self.sample_rate_hz])?;
        w.ints("input_delays", &self.input_delays)?;
        w.ints("in_keep", &self.input_keep)?;
        w.map(["in_xmin", "in_xmax", "in_ymin", "in_ymax"], &self.input_map)?;
        w.matrix("IW", &self.iw)?;
        w.floats("b1", &[self.b1.len() as u64], self.b1.as_slice())?;
        w.strs("transfer1", &[], &[self.hidden_transfer.name()])?;
        w.matrix("LW", &self.lw)?;
        w.floats("b2", &[self.b2.len() as u64], self.b2.as_slice())?;
        w.strs("transfer2", &[], &[self.output_transfer.name()])?;
        w.map(["out_xmin", "out_xmax", "out_ymin", "out_ymax"], &self.output_map)?;
        if let Some(c) = &self.output_constants {
            w.ints("out_keep", &c.keep)?;
            w.floats("out_const", &[c.values.len() as u64], &c.values)?;
        }
        if let Some(f) = &self.feedback {
            w.ints("feedback_delays", &f.delays)?;
            w.matrix("FW", &f.weights)?;
            w.map(["fb_xmin", "fb_xmax", "fb_ymin", "fb_ymax"], &f.map)?;
        }
        if let Some(s) = self.score_output {
            w.ints_shaped("score_output", &[], &[s])?;
        }
        w.zip.finish().map_err(|e| TdnnError::Write(e.to_string()))?;
        Ok(())
    }
}

struct Writer<W: Write + Seek> {
    zip: zip::ZipWriter<W>,
}

fn werr(name: &str, e: impl std::fmt::Display) -> TdnnError {
    TdnnError::Write(format!("{name}: {e}"))
}

impl<W: Write + Seek> Writer<W> {
    fn start(&mut self, name: &str) -> Result<(), TdnnError> {
        let opts =
            zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
        self.zip.start_file(format!("{name}.npy"), opts).map_err(|e| werr(name, e))
    }

    fn floats(&mut self, name: &str, shape: &[u64], v: &[f64]) -> Result<(), TdnnError> {
        self.start(name)?;
        let mut npy = npyz::WriteOptions::new()
            .default_dtype()
            .shape(shape)
            .writer(&mut self.zip)
            .begin_nd()
            .map_err(|e| werr(name, e))?;
        npy.extend(v.iter().copied()).map_err(|e| werr(name, e))?;
        npy.finish().map_err(|e| werr(name, e))
    }

    fn matrix(&mut self, name: &str, m: &DMatrix<f64>) -> Result<(), TdnnError> {
        let rows: Vec<f64> =
            (0..m.nrows()).flat_map(|r| (0..m.ncols()).map(move |c| (r, c))).map(|i| m[i]).collect();
        self.floats(name, &[m.nrows() as u64, m.ncols() as u64], &rows)
    }

    fn ints(&mut self, name: &str, v: &[usize]) -> Result<(), TdnnError> {
        self.ints_shaped(name, &[v.len() as u64], v)
    }

    fn ints_shaped(&mut self, name: &str, shape: &[u64], v: &[usize]) -> Result<(), TdnnError> {
        self.start(name)?;
        let mut npy = npyz::WriteOptions::<i64>::new()
            .default_dtype()
            .shape(shape)
            .writer(&mut self.zip)
            .begin_nd()
            .map_err(|e| werr(name, e))?;
        npy.extend(v.iter().map(|&x| x as i64)).map_err(|e| werr(name, e))?;
        npy.finish().map_err(|e| werr(name, e))
    }

    fn strs(&mut self, name: &str, shape: &[u64], v: &[&str]) -> Result<(), TdnnError> {
        self.start(name)?;
        let width = v.iter().map(|s| s.chars().count()).max().unwrap_or(0).max(1);
        let ts: TypeStr = format!("<U{width}").parse().map_err(|e| werr(name, e))?;
        let mut npy = npyz::WriteOptions::<str>::new()
            .dtype(DType::Plain(ts))
            .shape(shape)
            .writer(&mut self.zip)
            .begin_nd()
            .map_err(|e| werr(name, e))?;
        for s in v {
            npy.push(*s).map_err(|e| werr(name, e))?;
        }
        npy.finish().map_err(|e| werr(name, e))
    }

    fn map(&mut self, names: [&str; 4], m: &Option<MapMinMax>) -> Result<(), TdnnError> {
        if let Some(m) = m {
            self.floats(names[0], &[m.xmin.len() as u64], &m.xmin)?;
            self.floats(names[1], &[m.xmax.len() as u64], &m.xmax)?;
            self.floats(names[2], &[], &[m.ymin])?;
            self.floats(names[3], &[], &[m.ymax])?;
        }
        Ok(())
    }
}

impl TdnnModel {
    /// Load and validate a model file from any reader (`docs/model-format.md`).
    /// Errors name the offending array.
    pub fn from_npz<R: Read + Seek>(reader: R) -> Result<TdnnModel, TdnnError> {
        TdnnModel::new(TdnnSpec::from_npz(reader)?)
    }

    /// Write the model file to any writer (read back by [`TdnnModel::from_npz`]
    /// and by `numpy.load`).
    pub fn save_npz<W: Write + Seek>(&self, writer: W) -> Result<(), TdnnError> {
        self.spec().write_npz(writer)
    }
}
