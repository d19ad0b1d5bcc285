//! Mesh stiffness: potential-energy tooth compliance, root crack, angle-dependent tables.

pub mod table;

pub use table::MeshTable;
