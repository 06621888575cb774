//! Boundary conditions. Walls are fixed ghost particles (Adami, Hu & Adams 2012); periodic
//! axes are a concern of the neighbour search ([`crate::neighbours::Periodicity`]).

pub mod walls;
