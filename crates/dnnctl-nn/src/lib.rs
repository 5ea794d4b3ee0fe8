//! placeholder (being written)
pub mod batch;
pub mod error;
pub mod net;
pub mod scaling;
pub mod tanh;
pub mod train;
