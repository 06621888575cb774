//! Boundary conditions. Walls are fixed ghost particles (Adami, Hu & Adams 2012); periodic
//! axes are a concern of the neighbour search ([`crate::neighbours::Periodicity`]); open
//! boundaries (inflow, buffer, outflow) and their prescribed profiles are [`open`] and
//! [`profile`].

pub mod open;
pub mod profile;
pub mod scattered;
pub mod walls;
