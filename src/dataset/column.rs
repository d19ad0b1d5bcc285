//! Typed 1-D columns (labels and metadata), one value per sample.

use crate::dataset::schema::Dtype;
use crate::error::{Error, Result};

/// A column of values.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// 32-bit signed integers.
    I32(Vec<i32>),
    /// 64-bit unsigned integers.
    U64(Vec<u64>),
    /// 64-bit floats.
    F64(Vec<f64>),
}

impl Column {
    /// An empty column of a dtype.
    pub fn empty(dtype: Dtype) -> Self {
        match dtype {
            Dtype::I32 => Column::I32(Vec::new()),
            Dtype::U64 => Column::U64(Vec::new()),
            Dtype::F64 => Column::F64(Vec::new()),
        }
    }

    /// Its dtype.
    pub fn dtype(&self) -> Dtype {
        match self {
            Column::I32(_) => Dtype::I32,
            Column::U64(_) => Dtype::U64,
            Column::F64(_) => Dtype::F64,
        }
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        match self {
            Column::I32(v) => v.len(),
            Column::U64(v) => v.len(),
            Column::F64(v) => v.len(),
        }
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Append another column of the same dtype.
    pub fn extend(&mut self, other: &Column) -> Result<()> {
        match (self, other) {
            (Column::I32(a), Column::I32(b)) => a.extend_from_slice(b),
            (Column::U64(a), Column::U64(b)) => a.extend_from_slice(b),
            (Column::F64(a), Column::F64(b)) => a.extend_from_slice(b),
            (a, b) => {
                return Err(Error::Numerical(format!(
                    "column dtype changed from {} to {}",
                    a.dtype().name(),
                    b.dtype().name()
                )))
            }
        }
        Ok(())
    }

    /// Values `range` as a new column.
    pub fn slice(&self, range: std::ops::Range<usize>) -> Column {
        match self {
            Column::I32(v) => Column::I32(v[range].to_vec()),
            Column::U64(v) => Column::U64(v[range].to_vec()),
            Column::F64(v) => Column::F64(v[range].to_vec()),
        }
    }

    /// Value `i` as f64 (for splits and summaries).
    pub fn get_f64(&self, i: usize) -> f64 {
        match self {
            Column::I32(v) => v[i] as f64,
            Column::U64(v) => v[i] as f64,
            Column::F64(v) => v[i],
        }
    }

    /// Write as a 1-D dataset `name` in `group` (gzip when large).
    pub fn write(&self, group: &hdf5::Group, name: &str) -> Result<hdf5::Dataset> {
        fn w<T: hdf5::H5Type>(g: &hdf5::Group, name: &str, v: &[T]) -> Result<hdf5::Dataset> {
            let mut b = g.new_dataset_builder();
            if v.len() >= 4096 {
                b = b.chunk(v.len().min(65_536)).shuffle().deflate(4);
            }
            // Fletcher-32 checksum of every chunk (an empty dataset has no chunk to protect).
            if !v.is_empty() {
                b = b.fletcher32();
            }
            Ok(b.with_data(v).create(name)?)
        }
        match self {
            Column::I32(v) => w(group, name, v),
            Column::U64(v) => w(group, name, v),
            Column::F64(v) => w(group, name, v),
        }
    }

    /// Read a 1-D dataset, converting to `dtype`.
    pub fn read(ds: &hdf5::Dataset, dtype: Dtype) -> Result<Column> {
        Ok(match dtype {
            Dtype::I32 => Column::I32(ds.read_raw()?),
            Dtype::U64 => Column::U64(ds.read_raw()?),
            Dtype::F64 => Column::F64(ds.read_raw()?),
        })
    }

    /// Read a 1-D dataset in its stored dtype (i32/u64/f64 families).
    pub fn read_native(ds: &hdf5::Dataset) -> Result<Column> {
        use hdf5::types::{IntSize, TypeDescriptor};
        let td = ds.dtype()?.to_descriptor()?;
        let dtype = match td {
            TypeDescriptor::Float(_) => Dtype::F64,
            TypeDescriptor::Unsigned(IntSize::U8) => Dtype::U64,
            TypeDescriptor::Unsigned(_) => Dtype::U64,
            TypeDescriptor::Integer(_) => Dtype::I32,
            other => {
                return Err(Error::Hdf5(format!(
                    "{}: unsupported column type {other:?}",
                    ds.name()
                )))
            }
        };
        Column::read(ds, dtype)
    }
}
