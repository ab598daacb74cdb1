//! Arguments from Python: ids, configurations and id pairs, as numpy arrays (read in
//! place when they are C-contiguous) or as lists. A wrong type or dtype is a `TypeError`,
//! a wrong shape or a negative id a `ValueError`, each naming the argument.

use crate::errors::value_error;
use numpy::{
    PyArrayDescrMethods, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyOverflowError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::PyInt;

fn type_error(message: String) -> PyErr {
    PyTypeError::new_err(message)
}

fn dtype_name(array: &Bound<'_, PyUntypedArray>) -> String {
    array
        .dtype()
        .str()
        .map(|s| s.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// One node id: a Python int (or numpy integer) in [0, 2^64).
pub fn id(value: &Bound<'_, PyAny>, what: &str) -> PyResult<u64> {
    match value.extract::<u64>() {
        Ok(id) => Ok(id),
        Err(e)
            if e.is_instance_of::<PyOverflowError>(value.py())
                || value.is_instance_of::<PyInt>() =>
        {
            Err(value_error(format!(
                "{what}: {value} is not a node id (an integer in [0, 2^64))"
            )))
        }
        Err(_) => Err(type_error(format!(
            "{what}: expected an int, got {}",
            value
                .get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_default()
        ))),
    }
}

/// The values of a numpy array, as u64 ids, whatever its integer dtype.
fn integer_array(array: &Bound<'_, PyUntypedArray>, what: &str) -> PyResult<Vec<u64>> {
    let kind = array.dtype().kind();
    if kind != b'i' && kind != b'u' {
        return Err(type_error(format!(
            "{what}: dtype {}, expected an integer dtype (uint64 or int64)",
            dtype_name(array)
        )));
    }
    let py = array.py();
    let flat = array.call_method1("reshape", (-1,))?;
    if let Ok(values) = flat.cast::<numpy::PyArray1<u64>>() {
        return Ok(values.readonly().as_array().to_vec());
    }
    // Any other integer dtype: widened to int64 (exact), then checked for negatives.
    let widened = flat.call_method1("astype", (numpy::dtype::<i64>(py),))?;
    let values = widened.cast::<numpy::PyArray1<i64>>()?.readonly();
    values
        .as_array()
        .iter()
        .map(|&v| {
            u64::try_from(v).map_err(|_| {
                value_error(format!(
                    "{what}: {v} is not a node id (an integer in [0, 2^64))"
                ))
            })
        })
        .collect()
}

/// A 1-D sequence of ids: a numpy integer array or a list of ints.
pub fn ids(value: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<u64>> {
    if let Ok(array) = value.cast::<PyUntypedArray>() {
        if array.ndim() != 1 {
            return Err(value_error(format!(
                "{what}: shape {:?}, expected a 1-D array",
                array.shape()
            )));
        }
        return integer_array(array, what);
    }
    sequence(value, what)?
        .iter()
        .enumerate()
        .map(|(i, v)| id(v, &format!("{what}[{i}]")))
        .collect()
}

fn sequence<'py>(value: &Bound<'py, PyAny>, what: &str) -> PyResult<Vec<Bound<'py, PyAny>>> {
    if value.is_instance_of::<pyo3::types::PyString>() {
        return Err(type_error(format!("{what}: expected a sequence, got str")));
    }
    value.extract::<Vec<Bound<'py, PyAny>>>().map_err(|_| {
        type_error(format!(
            "{what}: expected a numpy array or a sequence, got {}",
            value
                .get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_default()
        ))
    })
}

/// `(n, 2)` id pairs: a numpy integer array of that shape or a list of pairs.
pub fn pairs(value: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<(u64, u64)>> {
    if let Ok(array) = value.cast::<PyUntypedArray>() {
        let shape = array.shape().to_vec();
        let empty = shape.iter().product::<usize>() == 0 && shape.len() <= 2;
        if !(empty || shape.len() == 2 && shape[1] == 2) {
            return Err(value_error(format!(
                "{what}: shape {shape:?}, expected (n, 2)"
            )));
        }
        let flat = integer_array(array, what)?;
        return Ok(flat.chunks_exact(2).map(|p| (p[0], p[1])).collect());
    }
    sequence(value, what)?
        .iter()
        .enumerate()
        .map(|(i, pair)| {
            let ends = sequence(pair, &format!("{what}[{i}]"))?;
            if ends.len() != 2 {
                return Err(value_error(format!(
                    "{what}[{i}]: {} ids, expected 2",
                    ends.len()
                )));
            }
            Ok((
                id(&ends[0], &format!("{what}[{i}][0]"))?,
                id(&ends[1], &format!("{what}[{i}][1]"))?,
            ))
        })
        .collect()
}

fn float_array<'py>(array: &Bound<'py, PyUntypedArray>, what: &str) -> PyResult<()> {
    let dtype = array.dtype();
    if !dtype.is_equiv_to(&numpy::dtype::<f64>(array.py())) {
        return Err(type_error(format!(
            "{what}: dtype {}, expected float64 (convert with .astype(float))",
            dtype_name(array)
        )));
    }
    Ok(())
}

/// One configuration: a 1-D float64 numpy array or a sequence of floats.
pub fn point(value: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    if let Ok(array) = value.cast::<PyUntypedArray>() {
        float_array(array, what)?;
        if array.ndim() != 1 {
            return Err(value_error(format!(
                "{what}: shape {:?}, expected a 1-D array",
                array.shape()
            )));
        }
        let values: PyReadonlyArray1<'_, f64> = array.cast::<numpy::PyArray1<f64>>()?.readonly();
        return Ok(values.as_array().to_vec());
    }
    sequence(value, what)?
        .iter()
        .enumerate()
        .map(|(i, v)| {
            v.extract::<f64>().map_err(|_| {
                type_error(format!(
                    "{what}[{i}]: expected a float, got {}",
                    v.get_type()
                        .name()
                        .map(|n| n.to_string())
                        .unwrap_or_default()
                ))
            })
        })
        .collect()
}

/// Configurations, one a row: a 2-D float64 numpy array (read in place when C-contiguous)
/// or a list of sequences of floats.
pub enum Points<'py> {
    Array(PyReadonlyArray2<'py, f64>),
    Owned {
        values: Vec<f64>,
        rows: usize,
        columns: usize,
    },
}

impl Points<'_> {
    pub fn rows(&self) -> usize {
        match self {
            Points::Array(a) => a.shape()[0],
            Points::Owned { rows, .. } => *rows,
        }
    }

    pub fn columns(&self) -> usize {
        match self {
            Points::Array(a) => a.shape()[1],
            Points::Owned { columns, .. } => *columns,
        }
    }

    /// The values row after row.
    pub fn flat(&mut self) -> &[f64] {
        if let Points::Array(a) = self {
            // `as_slice` also takes a Fortran-ordered array, whose memory is column after
            // column: only a C-ordered one is read in place.
            if !a.is_c_contiguous() || a.as_slice().is_err() {
                let (rows, columns) = (a.shape()[0], a.shape()[1]);
                let values = a.as_array().iter().copied().collect();
                *self = Points::Owned {
                    values,
                    rows,
                    columns,
                };
            }
        }
        match self {
            Points::Array(a) => a.as_slice().expect("checked contiguous"),
            Points::Owned { values, .. } => values,
        }
    }
}

pub fn points<'py>(value: &Bound<'py, PyAny>, what: &str) -> PyResult<Points<'py>> {
    if let Ok(array) = value.cast::<PyUntypedArray>() {
        float_array(array, what)?;
        if array.ndim() != 2 {
            // An empty 1-D array is no configurations.
            if array.ndim() == 1 && array.shape()[0] == 0 {
                return Ok(Points::Owned {
                    values: Vec::new(),
                    rows: 0,
                    columns: 0,
                });
            }
            return Err(value_error(format!(
                "{what}: shape {:?}, expected (n, dimension)",
                array.shape()
            )));
        }
        return Ok(Points::Array(
            array.cast::<numpy::PyArray2<f64>>()?.readonly(),
        ));
    }
    let rows = sequence(value, what)?;
    let mut values = Vec::new();
    let mut columns = 0;
    for (i, row) in rows.iter().enumerate() {
        let q = point(row, &format!("{what}[{i}]"))?;
        if i == 0 {
            columns = q.len();
        } else if q.len() != columns {
            return Err(value_error(format!(
                "{what}[{i}]: {} values, but {what}[0] has {columns}",
                q.len()
            )));
        }
        values.extend(q);
    }
    Ok(Points::Owned {
        values,
        rows: rows.len(),
        columns,
    })
}
