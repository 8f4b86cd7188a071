//! How an episode ended: its status and the measured grasp.

use super::*;

/// How an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum GraspStatus {
    /// The open hand intersects the object: rejected before simulation.
    Collision,
    /// The hand starts inside the object: rejected before simulation.
    Inside,
    /// The open hand reaches below the table the object stands on: rejected before simulation.
    Table,
    /// The open hand cannot come straight in along its approach from the pre-grasp pose
    /// without touching the object (checked with the table): rejected before simulation.
    Approach,
    /// Nothing of the object lies between the fingers, or in the volume they sweep when
    /// closing: rejected before simulation.
    Miss,
    /// The fingers closed without both touching the object.
    NoContact,
    /// The object was lost during the shake.
    Dropped,
    /// Dropped, and dropped again with more substeps, but held by a run with still more
    /// ([`PhysicsConfig::recheck_drops_factors`]): a grasp at the edge of holding, whose
    /// verdict the solver's order decides. Not a success.
    Unsettled,
    /// Rapier reported a finger penetrating the object deeper than trusted.
    Anomaly,
    /// The shake was stopped once the object had slipped as far as the episode's slip limit
    /// (the elite of its cell): whether it would have held is not known.
    Outclassed,
    /// The object is still between the fingers after the shake.
    Held,
}

/// The outcome of one episode.
#[derive(Clone, Debug, PartialEq)]
pub struct GraspOutcome {
    /// How it ended.
    pub status: GraspStatus,
    /// Finger opening after closing (m).
    pub width_m: f32,
    /// p_g: mean finger-object contact point after closing, in the object frame.
    pub contact: Point3<f32>,
    /// Clamping force after the shake (N): the finger contact forces (impulse / dt, summed over
    /// both fingers' contacts) divided by the two jaws.
    pub force_n: f32,
    /// Largest drift of the object relative to the hand during the shake (m); smaller is steadier.
    pub slip_m: f32,
    /// Simulation steps run.
    pub steps: u32,
}

impl GraspOutcome {
    /// Whether the grasp held.
    pub fn success(&self) -> bool {
        self.status == GraspStatus::Held
    }

    /// Whether the fingers closed on the object (a candidate parent for the search).
    pub fn touched(&self) -> bool {
        matches!(
            self.status,
            GraspStatus::Held
                | GraspStatus::Dropped
                | GraspStatus::Unsettled
                | GraspStatus::Anomaly
                | GraspStatus::Outclassed
        )
    }

    /// The outcome of a grasp rejected by the pre-checks, before simulation.
    pub(crate) fn rejected(status: GraspStatus) -> Self {
        Self {
            status,
            width_m: 0.0,
            contact: Point3::origin(),
            force_n: 0.0,
            slip_m: 0.0,
            steps: 0,
        }
    }
}
