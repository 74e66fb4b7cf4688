//! # vm-py: Python bindings (pyo3) — placeholder until the bindings issue
//!
//! The crate exists so that the workspace has its final shape; the pyo3 module, the MuJoCo
//! testbed and the benchmark arrive with their own issues.

pub use vm_core;
