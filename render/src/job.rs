//! What a render asks a backend to deposit (read by the GPU backend; the CPU path builds its
//! splats directly).

/// What a render asks the GPU for: the channels of `gpu`'s deposit.
#[derive(Clone, Copy, Debug)]
#[cfg_attr(not(feature = "gpu"), allow(dead_code))] // read by the GPU backend only
pub(crate) struct Job {
    /// A cross section (3D data: the plane integral of the slice through each particle).
    pub slice: bool,
    /// Weights divided by ρ (the volume element m/ρ).
    pub volume: bool,
    /// Channel 0 multiplied by the quantity.
    pub quantity: bool,
    /// Two channels (numerator, denominator), divided after the deposit.
    pub two: bool,
}
