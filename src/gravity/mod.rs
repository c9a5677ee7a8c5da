//! Self-gravity: the gas's own gravity by the kd-tree, softened with the SPH kernel and each
//! particle's own h (Price & Monaghan 2007), with the grad-h term that keeps energy conserved
//! when h varies. On only in scenes with a `[gravity]` section; 3D, open domains.
//!
//! The acceleration of particle a is
//!
//! a_a = −G Σ_b m_b ½[m(q_a) + m(q_b)]/r² r̂_ab − (G/2) Σ_b m_b [ζ_a/Ω_a F(r, h_a) + ζ_b/Ω_b F(r, h_b)] r̂_ab
//!
//! with m(q) the kernel's mass inside q = r/h ([`softening`]), F = ∂W/∂r and
//! ζ_a = (∂h_a/∂ρ_a) Σ_b m_b ∂φ(r_ab, h_a)/∂h_a formed in the density pass ([`GradHTerm`]); the
//! potential per unit mass is Φ_a = G Σ_b m_b ½[φ(r, h_a) + φ(r, h_b)] (the particle itself
//! included), and the energy ½ Σ_a m_a Φ_a is what these forces conserve. Pairs beyond both
//! supports are Newtonian; far nodes act through their multipoles: by default node on node, each
//! node's Taylor series passed down the tree ([`dual`]), or by one walk per leaf ([`walk`]).
//!
//! [`plugin`] is its part in a run ([`GravityRun`]).

pub mod dual;
mod lanes;
pub mod moments;
pub mod plugin;
pub mod softening;
mod tiles;
pub mod walk;

use crate::options::{Range, Visitor};
pub use plugin::{GradHTerm, GravityRun, SelfGravitySignal};

/// How the tree's walk takes the far nodes' multipoles to the particles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FarField {
    /// Symmetric node–node interactions, each node's Taylor series passed down the tree to its
    /// leaves (a dual-tree walk, [`dual`]; the default): O(N), momentum conserved to rounding.
    NodeNode,
    /// One walk per leaf ([`walk`]): the far nodes summed once per leaf into a Taylor series
    /// about its centre of mass (PHANTOM's method), evaluated at each particle.
    Expansion,
    /// Evaluated at each particle from each far node: no expansion error, one node sum per
    /// particle.
    PerParticle,
}

/// The `[gravity]` section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GravityOptions {
    /// The gravitational constant in code units.
    pub g: f64,
    /// θ: two nodes act on each other through their multipoles when
    /// s_A + s_B + ½|s_A − s_B| < θ r (the node-node walk), a node on a leaf when
    /// s_leaf + s_node < θ r (the leaf walk).
    pub opening_angle: f64,
    pub far_field: FarField,
}

impl Default for GravityOptions {
    fn default() -> Self {
        GravityOptions {
            g: 1.0,
            opening_angle: 0.5,
            far_field: FarField::NodeNode,
        }
    }
}

impl crate::options::Section for GravityOptions {
    fn name(&self) -> &'static str {
        "gravity"
    }

    fn doc(&self) -> &'static str {
        "Self-gravity: the kd-tree's multipoles far away, the kernel-softened force near"
    }

    fn visit(&mut self, v: &mut Visitor) {
        v.real(
            "G",
            &mut self.g,
            Range::POSITIVE,
            "gravitational constant in code units",
        );
        v.real(
            "opening_angle",
            &mut self.opening_angle,
            Range::open_closed(0.0, 1.0),
            "θ: two nodes act on each other through their multipoles when s_A + s_B + \
             |s_A - s_B|/2 < θ r, s each node's radius about its centre of mass (PHANTOM's \
             tree_accuracy; smaller is more accurate and dearer)",
        );
        v.choice(
            "far_field",
            &mut self.far_field,
            &[
                ("node-node", FarField::NodeNode),
                ("expansion", FarField::Expansion),
                ("per-particle", FarField::PerParticle),
            ],
            "the walk: symmetric node-node interactions with each node's Taylor series passed \
             down the tree (a dual-tree walk: O(N), momentum exact), or one walk per leaf with \
             the far nodes in a Taylor series about the leaf's centre (PHANTOM's method), or \
             evaluated at each particle",
        );
    }
}

impl GravityOptions {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.g > 0.0 && self.g.is_finite()) {
            return Err(format!("gravity.G must be > 0, got {}", self.g));
        }
        if !(self.opening_angle > 0.0 && self.opening_angle <= 1.0) {
            return Err(format!(
                "gravity.opening_angle must be in (0, 1], got {}",
                self.opening_angle
            ));
        }
        Ok(())
    }
}
