//! The grid of elites that ME-scs keeps: per archive cell, the successful grasp with the least
//! slip; and, until the first success, per cell the touching grasp with the least slip, so that
//! mutation has parents from the start.

use super::episode::GraspOutcome;
use super::search::Genome;
use nalgebra::Isometry3;
use std::collections::BTreeMap;

/// An archive cell: the 1 cm voxel of the grasp position.
pub(crate) type Cell = [i32; 3];

/// One elite: its genome, the grasp it decodes to, and how its episode ended.
#[derive(Clone, Debug)]
pub(crate) struct Elite {
    /// The genome.
    pub(crate) genome: Genome,
    /// `object_from_hand`.
    pub(crate) pose: Isometry3<f32>,
    /// The nominal episode's outcome.
    pub(crate) outcome: GraspOutcome,
}

/// The elites by cell. Invariant: a cell's elite is replaced only by a strictly smaller slip,
/// so within a batch an elite's slip only falls (what racing the shakes relies on).
#[derive(Debug, Default)]
pub(crate) struct MapElites {
    successes: BTreeMap<Cell, Elite>,
    touched: BTreeMap<Cell, Elite>,
}

impl MapElites {
    /// The parents mutation draws from: the successful elites, or the touching ones while
    /// there is no success yet.
    pub(crate) fn parents(&self) -> Vec<&Elite> {
        if self.successes.is_empty() {
            self.touched.values().collect()
        } else {
            self.successes.values().collect()
        }
    }

    /// The slip a grasp aimed at `cell` must stay under to replace its elite (infinite for an
    /// empty cell).
    pub(crate) fn slip_to_beat(&self, cell: &Cell) -> f32 {
        self.successes
            .get(cell)
            .map_or(f32::INFINITY, |e| e.outcome.slip_m)
    }

    /// Offers an evaluated genome: a success competes for its cell among the successes, a
    /// touching failure among the touched; others are dropped. Returns whether it was kept.
    pub(crate) fn offer(&mut self, cell: Cell, elite: Elite) -> bool {
        let target = if elite.outcome.success() {
            &mut self.successes
        } else if elite.outcome.touched() {
            &mut self.touched
        } else {
            return false;
        };
        let better = target
            .get(&cell)
            .is_none_or(|e| elite.outcome.slip_m < e.outcome.slip_m);
        if better {
            target.insert(cell, elite);
        }
        better
    }

    /// Cells with a successful elite.
    pub(crate) fn cells(&self) -> usize {
        self.successes.len()
    }

    /// The successful elites in cell order.
    pub(crate) fn into_elites(self) -> Vec<(Cell, Elite)> {
        self.successes.into_iter().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qd::GraspStatus;

    fn elite(status: GraspStatus, slip: f32) -> Elite {
        Elite {
            genome: Genome::default(),
            pose: Isometry3::identity(),
            outcome: GraspOutcome {
                slip_m: slip,
                ..GraspOutcome::rejected(status)
            },
        }
    }

    #[test]
    fn a_cell_keeps_the_least_slip_and_touched_grasps_are_parents_until_a_success() {
        let mut grid = MapElites::default();
        assert!(!grid.offer([0, 0, 0], elite(GraspStatus::Miss, 0.0)));
        assert!(grid.offer([0, 0, 0], elite(GraspStatus::Dropped, 0.02)));
        assert_eq!(grid.cells(), 0);
        assert_eq!(grid.parents().len(), 1, "the touched grasp is a parent");
        assert_eq!(grid.slip_to_beat(&[0, 0, 0]), f32::INFINITY);
        assert!(grid.offer([0, 0, 0], elite(GraspStatus::Held, 0.010)));
        assert!(
            !grid.offer([0, 0, 0], elite(GraspStatus::Held, 0.010)),
            "strictly smaller"
        );
        assert!(grid.offer([0, 0, 0], elite(GraspStatus::Held, 0.004)));
        assert!(grid.offer([1, 0, 0], elite(GraspStatus::Held, 0.030)));
        assert_eq!(grid.slip_to_beat(&[0, 0, 0]), 0.004);
        assert_eq!(grid.cells(), 2);
        assert!(
            grid.parents().iter().all(|p| p.outcome.success()),
            "successes only, once there are some"
        );
        let elites = grid.into_elites();
        assert_eq!(elites[0].0, [0, 0, 0]);
        assert_eq!(elites[1].1.outcome.slip_m, 0.030);
    }
}
