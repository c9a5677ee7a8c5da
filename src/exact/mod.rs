//! Analytic and semi-analytic reference solutions that the solver's tests compare against.
//!
//! Each module is self-contained (it uses only `std`) so that a bug in the solver can never
//! leak into the answer it is checked against: [`riemann`] is the exact Riemann solver for the
//! ideal-gas Euler equations (shock tubes), [`sedov`] the Sedov–Taylor point-blast similarity
//! solution in one, two and three dimensions, and [`kelvin_helmholtz`] the initial conditions
//! of Robertson et al. (2010) together with the linear growth rate of the Kelvin–Helmholtz
//! instability they seed, and [`dusty`] the dusty box, the linear dusty wave of Laibe & Price
//! (2011) and the strongly coupled dusty shock.

pub mod dusty;
pub mod kelvin_helmholtz;
pub mod lane_emden;
pub mod riemann;
pub mod ring;
pub mod sedov;
