//! numpy arrays in and out: type, dtype and shape checks (shape messages from
//! `ins_core::batch`), zero-copy views of C-contiguous inputs, and core columns
//! moved into numpy arrays without copying.

use crate::errors::{InputError, input_error};
use numpy::ndarray::{ArrayViewD, CowArray, IxDyn};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn,
    PyUntypedArray, PyUntypedArrayMethods, dtype,
};
use pyo3::prelude::*;

/// A borrowed input array of element type `T`, checked for dtype and shape.
pub fn array<'py, T: numpy::Element>(
    name: &'static str,
    obj: &Bound<'py, PyAny>,
    rows: Option<usize>,
    cols: Option<usize>,
) -> PyResult<PyReadonlyArrayDyn<'py, T>> {
    let py = obj.py();
    let want = dtype::<T>(py);
    let Ok(untyped) = obj.cast::<PyUntypedArray>() else {
        let got = obj.get_type().name()?;
        return Err(InputError::new_err(format!(
            "{name}: expected a numpy array of dtype {want}, got {got}; convert with numpy.asarray(x, dtype={want})"
        )));
    };
    let got = untyped.dtype();
    if !got.is_equiv_to(&want) {
        return Err(InputError::new_err(format!(
            "{name}: expected dtype {want}, got {got}; convert with numpy.asarray(x, dtype={want})"
        )));
    }
    ins_core::batch::check_shape(name, untyped.shape(), rows, cols).map_err(input_error)?;
    obj.cast::<PyArrayDyn<T>>()?
        .try_readonly()
        .map_err(|e| InputError::new_err(format!("{name}: cannot read the array: {e}")))
}

/// The number of rows of a checked array.
pub fn rows<T: numpy::Element>(a: &PyReadonlyArrayDyn<'_, T>) -> usize {
    a.shape().first().copied().unwrap_or(0)
}

/// The data in C order: a view when the array is C-contiguous, else a copy.
pub fn c_order<'a, T: Clone>(view: ArrayViewD<'a, T>) -> CowArray<'a, T, IxDyn> {
    if view.is_standard_layout() {
        CowArray::from(view)
    } else {
        CowArray::from(view.as_standard_layout().into_owned())
    }
}

/// The flat slice of an array in C order (always `Some` after [`c_order`]).
pub fn flat<'a, T>(a: &'a CowArray<'_, T, IxDyn>) -> &'a [T] {
    a.as_slice().unwrap_or_default()
}

/// A vector of `(N,)` as a numpy array, moved.
pub fn vector<'py, T: numpy::Element>(py: Python<'py>, v: Vec<T>) -> Bound<'py, PyArray1<T>> {
    v.into_pyarray(py)
}

/// A flat row-major vector of `(N, cols)` as a numpy array, moved.
pub fn matrix<'py>(py: Python<'py>, v: Vec<f64>, cols: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = v.len() / cols;
    v.into_pyarray(py).reshape([n, cols])
}

/// Three numbers of one sample (a list, tuple or array of length 3).
pub fn triple(name: &'static str, obj: &Bound<'_, PyAny>) -> PyResult<[f64; 3]> {
    obj.extract::<[f64; 3]>().map_err(|_| InputError::new_err(format!("{name}: expected 3 numbers")))
}
