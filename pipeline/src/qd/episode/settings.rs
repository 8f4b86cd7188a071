//! The settings of a simulated episode: steps, substeps, solver and contact options.

use super::*;

/// Settings of the simulated episode. Field names carry their units; archive files keep the
/// names without them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhysicsConfig {
    /// Time step while the fingers close (s): short, so that a closing finger moves less
    /// than [`Self::prediction_distance_m`] and more per step.
    #[serde(rename = "dt")]
    pub dt_s: f32,
    /// Solver substeps per closing step. The outcome of a grasp is only trusted once it no
    /// longer changes with more: with the defaults, the grasps held are 95 % of those held
    /// with ten times the substeps (knife and mug; see BENCHMARKS.md).
    pub substeps: usize,
    /// Time step of the lift and shake (s). The closed grasp is carried into a world of its
    /// own for them: the shake reaches the object as the hand frame's inertial forces,
    /// smooth over a step, so longer steps than the closing fingers need keep the outcomes.
    #[serde(default = "shake_dt_default", rename = "shake_dt")]
    pub shake_dt_s: f32,
    /// Solver substeps per step of the lift and shake.
    #[serde(default = "shake_substeps_default")]
    pub shake_substeps: usize,
    /// Whether the solver merges a finger's contact manifolds of nearly the same normal into
    /// one of at most four points (rapier's contact clustering). A pad pressed on a mesh has
    /// one manifold per triangle under it, each one a sequential constraint on the object;
    /// merged, a substep costs about half as much, and converged outcomes agree with the
    /// unmerged ones as closely as two converged unmerged runs agree with each other.
    #[serde(default = "contact_clustering_default")]
    pub contact_clustering: bool,
    /// Relaxation passes per substep after the position-correcting one (rapier's stabilization
    /// iterations): they converge the velocities of the squeezed object within a substep, at
    /// a fraction of a substep's cost.
    #[serde(default = "stabilization_iterations_default")]
    pub stabilization_iterations: usize,
    /// How many times the substeps a grasp that dropped runs again with, to confirm it (1: not
    /// confirmed, nor rechecked). A drop happens at the edge of holding, where the verdict
    /// depends on the solver's convergence: of the mug's random grasps dropped with the default
    /// substeps, five times the substeps hold 36 %, and 8 % of those confirmed with three times
    /// (see BENCHMARKS.md, "Dropped verdicts").
    #[serde(default = "confirm_drops_factor_default")]
    pub confirm_drops_factor: usize,
    /// How many times the substeps a confirmed drop runs again with, one after another while it
    /// keeps failing: held by any, it is [`GraspStatus::Unsettled`]. Some grasps end one way or
    /// the other with the solver's order (on the knife, 5, 6, 8 and 10 times the substeps agree
    /// on 0.78-0.84 of their drops); these runs keep them out of the drops, and then 5, 8 and 10
    /// times the substeps hold at most 8 % of the knife's drops and 2 % of the mug's.
    #[serde(default = "recheck_drops_factors_default")]
    pub recheck_drops_factors: Vec<usize>,
    /// Velocity passes per substep (rapier's internal PGS iterations; 1 is rapier's default).
    #[serde(default = "pgs_iterations_default")]
    pub pgs_iterations: usize,
    /// Whether friction is solved in the position-correcting pass of each substep as well as
    /// in the relaxation passes. Off (rapier's default), the pads press the object back into
    /// place without friction, and a pinched object creeps a little each substep: with it on,
    /// the outcomes come nearer those of a solver given many more substeps.
    #[serde(default = "friction_in_bias_pass_default")]
    pub friction_in_bias_pass: bool,
    /// Whether a finger meets only the mesh triangles that can touch it this step
    /// ([`super::contact::FingerMeshDispatcher`]) instead of every triangle in its bounding
    /// box grown by a tenth (parry's default): the same contacts, fewer box-triangle tests.
    #[serde(default = "tight_finger_triangles_default")]
    pub tight_finger_triangles: bool,
    /// Whether the fingers meet the object in the episode as the convex hulls of the Franka
    /// finger mesh, nearly coplanar faces merged (within 0.4 mm of it;
    /// [`crate::qd::hull_triangle`]), rather than as their contact boxes
    /// ([`crate::hand::PandaHand::finger_box`], 2.5 mm proud of the hull at the finger's base
    /// and 3-4 mm at the tip's corners). On by default: the hull is the hand a robot has, and
    /// its verdicts agree with many more substeps as the boxes' do (BENCHMARKS.md, "Finger
    /// hulls").
    #[serde(default = "finger_hulls_default")]
    pub finger_hulls: bool,
    /// Natural frequency of the contact constraints (Hz); stiff so that 70 N fingers do not
    /// pass through thin walls or squeeze a 1.5 mm wall (at 300 Hz, with the solver converged,
    /// the pads sank 0.3-0.4 mm into it each).
    pub contact_hz: f32,
    /// Damping ratio of the contact constraints.
    pub contact_damping: f32,
    /// Object density (kg/m³).
    #[serde(rename = "density")]
    pub density_kg_per_m3: f32,
    /// Least mass the simulated object gets (kg): a lighter object is simulated with this
    /// mass (same centre of mass, inertia scaled alike). Rapier's contacts are soft in
    /// proportion to the mass, and 70 N fingers squeezed through a few grams of thin plate;
    /// the heavier object only makes the shake harder to survive.
    #[serde(rename = "min_mass")]
    pub min_mass_kg: f32,
    /// Gravity in the object's input frame (m/s²), switched on after closing.
    #[serde(rename = "gravity")]
    pub gravity_m_per_s2: [f32; 3],
    /// Longest closing phase (s).
    pub close_time_s: f32,
    /// Linear and angular damping of the object while the fingers close (1/s): the support it
    /// rests on, so that a finger touching first pushes it only while it pushes (quasi-static
    /// closing) instead of sending it drifting in zero gravity. Off for the shake.
    #[serde(rename = "closing_damping")]
    pub closing_damping_per_s: f32,
    /// Lift distance along -gravity before the shake (m).
    #[serde(rename = "lift")]
    pub lift_m: f32,
    /// Duration of the lift (s).
    pub lift_time_s: f32,
    /// Amplitude of the translational shake along each world axis (m).
    #[serde(rename = "shake_translation")]
    pub shake_translation_m: f32,
    /// Duration of one translational shake (s).
    pub shake_translation_period_s: f32,
    /// Amplitude of the rotational shake about each hand axis (rad).
    #[serde(rename = "shake_rotation")]
    pub shake_rotation_rad: f32,
    /// Duration of one rotational shake (s).
    pub shake_rotation_period_s: f32,
    /// Distance within which rapier generates (speculative) contacts (m).
    #[serde(rename = "prediction_distance")]
    pub prediction_distance_m: f32,
    /// A contact pair whose relative pose moved less than this since its last full update keeps
    /// its contacts (m; 0 disables recycling). Small, so that closing fingers are re-examined
    /// every step or two while a steady grasp is not recomputed from scratch.
    #[serde(rename = "contact_recycle_distance")]
    pub contact_recycle_distance_m: f32,
    /// Closing steps ([`Self::dt_s`]) without any finger contact after which the object counts
    /// as lost during the shake (the shake's steps are counted for as long).
    pub lost_steps: u32,
    /// Distance of the pre-grasp pose back along the approach (m): with [`Self::table`], the
    /// open hand must come straight in from there, as the arm's plan does.
    #[serde(rename = "approach_distance")]
    pub approach_distance_m: f32,
    /// Whether the object stands on a table (off by default, as in QD-Grasp-6DoF, whose object
    /// floats): a plane through its lowest point (along gravity)
    /// that the open hand must stay above, so that every grasp can be reached by an arm
    /// (grasps from below the object are rejected as [`GraspStatus::Table`]).
    pub table: bool,
    /// Deepest finger-object penetration still trusted (m); deeper contacts mark the episode
    /// as an anomaly (not a success).
    #[serde(rename = "max_penetration")]
    pub max_penetration_m: f32,
}

pub(super) fn shake_dt_default() -> f32 {
    PhysicsConfig::default().shake_dt_s
}

pub(super) fn shake_substeps_default() -> usize {
    PhysicsConfig::default().shake_substeps
}

pub(super) fn contact_clustering_default() -> bool {
    PhysicsConfig::default().contact_clustering
}

pub(super) fn stabilization_iterations_default() -> usize {
    PhysicsConfig::default().stabilization_iterations
}

pub(super) fn confirm_drops_factor_default() -> usize {
    PhysicsConfig::default().confirm_drops_factor
}

pub(super) fn recheck_drops_factors_default() -> Vec<usize> {
    PhysicsConfig::default().recheck_drops_factors
}

pub(super) fn pgs_iterations_default() -> usize {
    PhysicsConfig::default().pgs_iterations
}

pub(super) fn friction_in_bias_pass_default() -> bool {
    PhysicsConfig::default().friction_in_bias_pass
}

pub(super) fn finger_hulls_default() -> bool {
    PhysicsConfig::default().finger_hulls
}

pub(super) fn tight_finger_triangles_default() -> bool {
    PhysicsConfig::default().tight_finger_triangles
}

impl PhysicsConfig {
    /// These settings with drops confirmed ([`Self::confirm_drops_factor`]) but not rechecked:
    /// what a search needs, since a recheck only tells an unsettled failure from a drop and
    /// never makes a grasp a success.
    pub fn without_rechecks(&self) -> Self {
        Self {
            recheck_drops_factors: Vec::new(),
            ..self.clone()
        }
    }

    /// These settings with `factor` times the substeps of the closing and of the shake, and
    /// drops not confirmed again.
    pub fn finer(&self, factor: usize) -> Self {
        Self {
            substeps: self.substeps * factor,
            shake_substeps: self.shake_substeps * factor,
            confirm_drops_factor: 1,
            recheck_drops_factors: Vec::new(),
            ..self.clone()
        }
    }
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        Self {
            dt_s: 1.0 / 120.0,
            substeps: 12,
            shake_dt_s: 1.0 / 60.0,
            shake_substeps: 24,
            contact_clustering: true,
            stabilization_iterations: 2,
            pgs_iterations: 1,
            confirm_drops_factor: 3,
            recheck_drops_factors: vec![2, 4, 6],
            friction_in_bias_pass: true,
            tight_finger_triangles: true,
            finger_hulls: true,
            contact_hz: 600.0,
            contact_damping: 1.0,
            density_kg_per_m3: 700.0,
            min_mass_kg: 0.1,
            gravity_m_per_s2: [0.0, 0.0, -9.81],
            close_time_s: 0.6,
            closing_damping_per_s: 20.0,
            lift_m: 0.05,
            lift_time_s: 0.1,
            shake_translation_m: 0.005,
            shake_translation_period_s: 0.1,
            shake_rotation_rad: 0.1,
            shake_rotation_period_s: 0.15,
            prediction_distance_m: 0.0005,
            contact_recycle_distance_m: 0.0,
            lost_steps: 10,
            table: false,
            approach_distance_m: 0.1,
            max_penetration_m: 0.0015,
        }
    }
}
