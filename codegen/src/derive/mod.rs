//! Compiler phase 3: symbolic derivation with Symbolica.
//!
//! Every coordinate qₖ enters through two independent symbols sₖ = sin qₖ and
//! cₖ = cos qₖ, and every link length through a symbol ℓⱼ. Expressions are
//! polynomials in s, c and the parameters (with negative powers of ℓ), so
//! - the derivative is the chain rule `Dₖf = cₖ ∂f/∂sₖ − sₖ ∂f/∂cₖ + Σⱼ ∂f/∂ℓⱼ ∂ℓⱼ/∂qₖ`, with
//!   `∂ℓⱼ/∂qₖ = (dⱼ·Dₖdⱼ)/ℓⱼ` for the pin-to-pin vector dⱼ;
//! - `sin² + cos² = 1` is applied exactly by reducing every power sₖᵉ with e ≥ 2
//!   through sₖ² = 1 − cₖ², which gives each trigonometric polynomial one normal form:
//!   exact zeros vanish and B comes out free of a slew angle it does not depend on.
//!
//! B and ∂B/∂q are also derived in the **link form**: each link's unit vector
//! u = (cos ψ, sin ψ) in its hinge plane, its length rates ∂ℓ/∂qₖ, angle rates ∂ψ/∂qₖ
//! and their derivatives are symbols of their own ([`LinkQuantity`]), differentiated by
//! d cos ψ = −sin ψ dψ, d sin ψ = cos ψ dψ, and reduced with sin² ψ = 1 − cos² ψ. That
//! keeps |u| = 1 exact, where the normal form in λ = 1/ℓ cannot see it, and turns a
//! reflected drive inertia into m (∂ℓ/∂qᵢ)(∂ℓ/∂qⱼ). The emitter picks per entry.
//!
//! The model (thesis §4.1, eq. 2.16-2.19, with the actuator housing corrected as in
//! the seed notes): B(q) = Σ bodies (m J_vᵀJ_v + Ωᵀ I Ω) + Σ point masses m J_vᵀJ_v plus
//! the drive inertias, with Ω the angular Jacobian in body axes; τ_g = −∂V/∂q with
//! V = g Σ m z.

use symbolica::atom::{Atom, AtomCore, Symbol};
use symbolica::symbol;

use crate::error::{CodegenError, ErrorKind, SpecError};
use crate::expr::Expr;
use crate::model::{Axis, Configuration, CoordinateKind, DriveTarget, Model};

mod algebra;
mod deriver;
mod geometry;
mod layout;
mod quantities;

pub use algebra::rational;
pub(crate) use algebra::zero;
use algebra::*;
use deriver::*;
use geometry::*;
pub use layout::Layout;
use quantities::*;

/// Which variant is being derived.
#[derive(Debug, Clone, Copy)]
pub enum Mode<'a> {
    /// Parameter values folded in as exact rationals.
    Folded(&'a Configuration),
    /// Parameters are run-time inputs.
    Parametric,
}

/// A derived quantity of the parametric variant: a non-polynomial parameter
/// expression computed in Rust before the symbolic part.
#[derive(Debug, Clone)]
pub struct DerivedQuantity {
    /// The expression in parameters.
    pub expr: Expr,
}

/// The inputs of the generated functions, in order.
#[derive(Debug, Clone)]
pub enum Input {
    /// sin qₖ.
    Sin(usize),
    /// qₖ itself, a translation coordinate.
    Position(usize),
    /// cos qₖ.
    Cos(usize),
    /// A parameter, by index.
    Parameter(usize),
    /// A derived quantity, by index.
    Derived(usize),
    /// The inverse 1/ℓⱼ of a link length: every output is a polynomial in it, so the
    /// generated code divides once per link and multiplies for the powers.
    InverseLength(usize),
    /// A link quantity of [`Derivation::link_quantities`], by index.
    LinkQuantity(usize),
}

/// A quantity of one link that the link form of B treats as a variable of its own:
/// the components of the link's unit vector, its length and angle rates, and their
/// derivatives. Computed before the mass matrix from the sines, cosines and λ.
#[derive(Clone)]
pub struct LinkQuantity {
    /// Rust identifier of the value in the generated code.
    pub name: String,
    /// Its value in the stage 2 inputs (normal form).
    pub value: Atom,
    /// The symbol the link form uses for it.
    pub symbol: Atom,
    /// The fused evaluation's output that equals it, if any (length gradients and
    /// Hessians), by [`Layout`] index.
    pub output: Option<usize>,
}

/// Output of the derivation, ready to be optimised and emitted.
pub struct Derivation {
    /// Squared link lengths ℓⱼ² (stage 1, no ℓ inputs).
    pub length_squared: Vec<Atom>,
    /// Inputs of stage 1.
    pub stage1_inputs: Vec<Input>,
    /// The fused outputs (stage 2), in [`Layout`] order, in normal form.
    pub outputs: Vec<Atom>,
    /// B and ∂B/∂q (the first [`Layout::gravity`] outputs) as the unexpanded sums of
    /// products they were built as; exactly zero where the normal form is.
    pub structured_mass: Vec<Atom>,
    /// B and ∂B/∂q in the link form (normal form in the sines and cosines of coordinates
    /// and link angles, with the link quantities as variables); zero where the normal
    /// form is.
    pub link_mass: Vec<Atom>,
    /// The link form's sums of products as built, unexpanded.
    pub link_structured_mass: Vec<Atom>,
    /// τ_g (n entries) and V in the link form.
    pub link_gravity: Vec<Atom>,
    /// The link quantities the link forms use (exactly zero ones left out).
    pub link_quantities: Vec<LinkQuantity>,
    /// Inputs of stage 2 (stage 1 inputs followed by the link lengths).
    pub stage2_inputs: Vec<Input>,
    /// Atoms of the stage 2 inputs.
    pub stage2_atoms: Vec<Atom>,
    /// Atoms of the stage 1 inputs.
    pub stage1_atoms: Vec<Atom>,
    /// Derived quantities (parametric variant only).
    pub derived: Vec<DerivedQuantity>,
    /// Number of the fused evaluation's outputs that are exactly zero.
    pub zero_outputs: usize,
    /// Number of the fused evaluation's outputs (the momentum block follows them).
    pub fused_outputs: usize,
    /// Cumulative wall time after each derivation step \[s\].
    pub profile: Vec<(String, f64)>,
}

/// Derives every output of `model` in `mode`, phase by phase: frame poses, named points,
/// link geometry, the link form's variables, the energies, then the output blocks.
pub fn derive(model: &Model, mode: Mode) -> Result<Derivation, CodegenError> {
    let n = model.coordinates.len();
    let layout = Layout { n, links: model.links.len(), points: model.points.len() };
    let mut dv = Deriver::new(model, mode);
    let poses = frame_poses(&mut dv);
    let point_world = point_positions(&mut dv, &poses);
    let (link_d, length_squared) = link_geometry(&mut dv, &poses, &point_world)?;
    let (link_quantities, length_hessians) = link_variables(&mut dv, &link_d, layout);

    let mut profile = Profile::start();
    profile.mark("kinematics");
    let reference = reference_frame(&dv, &poses);
    let g = dv.quantity(&model.gravity);
    let energy = energies(&mut dv, &poses, &link_d, &point_world, &reference);
    profile.mark("bodies");
    let mut outputs = vec![zero(); layout.len()];
    let forms = mass_outputs(&dv, layout, &energy, &mut outputs, &mut profile);
    let link_gravity = gravity_outputs(&dv, layout, &energy, &g, &mut outputs);
    // ∂²ℓⱼ/∂qᵢ∂qₖ, for the centripetal part q̇ᵀ∇²ℓ q̇ of a link's acceleration.
    for (j, hessian) in length_hessians.into_iter().enumerate() {
        let at = layout.length_hessian(j);
        outputs[at..at + layout.tri()].clone_from_slice(&hessian);
    }
    for j in 0..layout.links {
        for k in 0..n {
            outputs[layout.length_gradients() + j * n + k] = dv.dlen[j][k].clone();
        }
    }
    profile.mark("gravity");
    point_outputs(&dv, layout, &point_world, &mut outputs);
    profile.mark("points");
    // Only the parametric variant emits the momentum function: the folded ones leave the
    // block out of their fused evaluation, so it is not derived for them.
    if let Mode::Parametric = mode {
        momentum_outputs(&dv, layout, &energy, &mut outputs);
        profile.mark("momentum");
    }
    // The fused evaluation's outputs (the momentum function's are counted apart).
    let zero_outputs = outputs[..layout.momentum()].iter().filter(|o| o.is_zero()).count();
    let stages = stage_inputs(&dv, layout);

    Ok(Derivation {
        length_squared,
        stage1_inputs: stages.stage1_inputs,
        outputs,
        structured_mass: forms.structured,
        link_mass: forms.link,
        link_structured_mass: forms.link_structured,
        link_quantities,
        link_gravity,
        stage2_inputs: stages.stage2_inputs,
        stage2_atoms: stages.stage2_atoms,
        stage1_atoms: stages.stage1_atoms,
        derived: dv.derived.into_iter().map(|(_, d, _)| d).collect(),
        zero_outputs,
        fused_outputs: layout.momentum(),
        profile: profile.marks,
    })
}

/// Cumulative wall time after each derivation step.
pub(crate) struct Profile {
    clock: std::time::Instant,
    marks: Vec<(String, f64)>,
}

impl Profile {
    fn start() -> Self {
        Profile { clock: std::time::Instant::now(), marks: Vec::new() }
    }
    fn mark(&mut self, what: &str) {
        let at = self.clock.elapsed().as_secs_f64();
        // `KNUCKLE_CODEGEN_TRACE=1`: each step as it ends, for a derivation that runs long.
        if std::env::var_os("KNUCKLE_CODEGEN_TRACE").is_some() {
            eprintln!("  {at:9.3} s  {what}");
        }
        self.marks.push((what.to_string(), at));
    }
}
