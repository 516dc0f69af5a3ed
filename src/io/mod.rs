//! Files in and out at the edge: atomic writes and the run record as CSV.

pub mod atomic;
pub mod record_csv;
