//! Small helpers over the hdf5 crate: scalar and string attributes, 1-D columns.

use std::str::FromStr;

use hdf5::types::VarLenUnicode;
use hdf5::Location;

use crate::error::{Error, Result};

fn vlu(s: &str) -> Result<VarLenUnicode> {
    VarLenUnicode::from_str(s).map_err(|e| Error::Hdf5(format!("string '{s}': {e}")))
}

/// Write a UTF-8 string attribute.
pub fn attr_str(loc: &Location, name: &str, value: &str) -> Result<()> {
    let a = loc.new_attr::<VarLenUnicode>().shape(()).create(name)?;
    a.as_writer().write_scalar(&vlu(value)?)?;
    Ok(())
}

/// Write a 1-D UTF-8 string-array attribute.
pub fn attr_strs<S: AsRef<str>>(loc: &Location, name: &str, values: &[S]) -> Result<()> {
    let v = values
        .iter()
        .map(|s| vlu(s.as_ref()))
        .collect::<Result<Vec<_>>>()?;
    let a = loc
        .new_attr::<VarLenUnicode>()
        .shape(v.len())
        .create(name)?;
    a.as_writer().write_raw(&v)?;
    Ok(())
}

/// Write a scalar numeric attribute.
pub fn attr_num<T: hdf5::H5Type>(loc: &Location, name: &str, value: T) -> Result<()> {
    let a = loc.new_attr::<T>().shape(()).create(name)?;
    a.as_writer().write_scalar(&value)?;
    Ok(())
}

/// Write a 1-D numeric attribute.
pub fn attr_nums<T: hdf5::H5Type>(loc: &Location, name: &str, values: &[T]) -> Result<()> {
    let a = loc.new_attr::<T>().shape(values.len()).create(name)?;
    a.as_writer().write_raw(values)?;
    Ok(())
}

/// Read a string attribute.
pub fn read_attr_str(loc: &Location, name: &str) -> Result<String> {
    let v: VarLenUnicode = loc.attr(name)?.as_reader().read_scalar()?;
    Ok(v.as_str().to_string())
}

/// Read a string-array attribute.
pub fn read_attr_strs(loc: &Location, name: &str) -> Result<Vec<String>> {
    let v: Vec<VarLenUnicode> = loc.attr(name)?.as_reader().read_raw()?;
    Ok(v.iter().map(|s| s.as_str().to_string()).collect())
}

/// Read a scalar numeric attribute.
pub fn read_attr_num<T: hdf5::H5Type>(loc: &Location, name: &str) -> Result<T> {
    Ok(loc.attr(name)?.as_reader().read_scalar()?)
}

/// Read an optional string attribute.
pub fn opt_attr_str(loc: &Location, name: &str) -> Option<String> {
    read_attr_str(loc, name).ok()
}

/// Write a scalar string dataset.
pub fn write_str_dataset(group: &hdf5::Group, name: &str, value: &str) -> Result<()> {
    let d = group
        .new_dataset::<VarLenUnicode>()
        .shape(())
        .create(name)?;
    d.as_writer().write_scalar(&vlu(value)?)?;
    Ok(())
}

/// Read a scalar string dataset.
pub fn read_str_dataset(group: &hdf5::Group, name: &str) -> Result<String> {
    let v: VarLenUnicode = group.dataset(name)?.as_reader().read_scalar()?;
    Ok(v.as_str().to_string())
}
