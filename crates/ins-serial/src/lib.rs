//! `ins-serial`: everything that turns bytes into samples.

pub mod arduino;
pub mod csv;
pub mod format;
