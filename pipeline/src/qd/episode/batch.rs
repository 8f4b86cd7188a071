//! Episodes run side by side: a closing world and a shaking world stepped in the same pass.

use rayon::prelude::*;

use super::*;

/// Simulates one grasp. `world_from_object` places the object (identity for the nominal
/// episode, a perturbed pose for a noisy replay); `object_from_hand` is the grasp, given in the
/// object's nominal frame, so the hand goes to `object_from_hand` in the world.
pub fn simulate(
    model: &ObjectModel,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    object_from_hand: &Isometry3<f32>,
    world_from_object: &Isometry3<f32>,
    friction: f32,
) -> GraspOutcome {
    let spec = EpisodeSpec {
        object_from_hand: *object_from_hand,
        world_from_object: *world_from_object,
        friction,
        slip_limit_m: f32::INFINITY,
    };
    simulate_batch(model, hand, physics, &[spec], 1)
        .pop()
        .expect("one outcome per episode")
}

/// Episodes side by side in one world, one per slot, each with the index of its spec.
pub(super) type Slots = Vec<Option<(usize, Episode)>>;

/// Steps `world` once if any slot holds an episode, and empties the slots whose episodes ended
/// or left the world, closed; `end` takes each one's index and how it left.
pub(super) fn step_slots(
    world: &mut PhysicsWorld,
    slots: &mut Slots,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    mut end: impl FnMut(usize, Progress),
) {
    if slots.iter().all(Option::is_none) {
        return;
    }
    world.step();
    for entry in slots.iter_mut() {
        let Some((i, episode)) = entry else { continue };
        match episode.after_step(world, hand, physics) {
            Progress::Running => {}
            left => {
                episode.scene.remove(world);
                end(*i, left);
                *entry = None;
            }
        }
    }
}

/// Simulates grasps side by side, each in its own slot so that they never touch; an episode
/// that ends makes room for the next. The fingers close in a world stepped at
/// [`PhysicsConfig::dt_s`], [`CLOSING_LANES_PER_LANE`] times `lanes` at a time; each closed grasp
/// queues for one of `lanes` slots (at most [`MAX_LANES`]) of a second world, stepped at
/// [`PhysicsConfig::shake_dt_s`], where it is lifted and shaken.
///
/// Why side by side: rapier packs contact constraints that share no body into SIMD lanes. One
/// episode's contacts all act on its object, so alone they fill one lane in four; side by
/// side, the episodes fill them. Each outcome is the same physics as [`simulate`]'s, but the
/// solver's order differs with the neighbours, so a grasp at the edge of holding can end
/// differently (as it can between two substep counts). For a given list and `lanes` the
/// outcomes are deterministic.
///
/// A [`GraspStatus::Dropped`] verdict is checked as [`simulate_chunks`] checks it, with all of
/// `specs` as one chunk.
pub fn simulate_batch(
    model: &ObjectModel,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    specs: &[EpisodeSpec],
    lanes: usize,
) -> Vec<GraspOutcome> {
    simulate_chunks(model, hand, physics, specs, specs.len(), lanes)
}

/// Simulates `specs` as [`simulate_batch`] does, in chunks of `chunk` (a pair of worlds each,
/// in parallel on rayon's pool), then checks the drops of all chunks together, side by side in
/// chunks of the same size, so that the few drops of each chunk still fill the lanes. The
/// chunks depend on `specs` alone: the outcomes are deterministic.
///
/// A drop happens at the edge of holding, where the verdict depends on the solver, so it is
/// checked. A dropped grasp runs again with [`PhysicsConfig::confirm_drops_factor`] times the
/// substeps, and that run's outcome is its own. If it drops again, it runs with each of
/// [`PhysicsConfig::recheck_drops_factors`] times the substeps in turn; held by any of them,
/// it is [`GraspStatus::Unsettled`], a grasp whose verdict the solver's order decides.
pub fn simulate_chunks(
    model: &ObjectModel,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    specs: &[EpisodeSpec],
    chunk: usize,
    lanes: usize,
) -> Vec<GraspOutcome> {
    let chunk = chunk.max(1);
    let run = |physics: &PhysicsConfig, specs: &[EpisodeSpec]| -> Vec<GraspOutcome> {
        specs
            .par_chunks(chunk)
            .flat_map_iter(|c| simulate_batch_once(model, hand, physics, c, lanes))
            .collect()
    };
    let mut outcomes = run(physics, specs);
    if physics.confirm_drops_factor <= 1 {
        return outcomes;
    }
    let factors = std::iter::once(physics.confirm_drops_factor)
        .chain(physics.recheck_drops_factors.iter().copied());
    let mut pending: Vec<usize> = (0..outcomes.len())
        .filter(|&i| outcomes[i].status == GraspStatus::Dropped)
        .collect();
    for (round, factor) in factors.enumerate() {
        if pending.is_empty() {
            break;
        }
        let again: Vec<EpisodeSpec> = pending.iter().map(|&i| specs[i]).collect();
        let checked = run(&physics.finer(factor), &again);
        let mut next = Vec::new();
        for (&i, outcome) in pending.iter().zip(checked) {
            let steps = outcomes[i].steps + outcome.steps;
            if round == 0 {
                outcomes[i] = GraspOutcome { steps, ..outcome };
                if outcomes[i].status == GraspStatus::Dropped {
                    next.push(i);
                }
            } else {
                outcomes[i].steps = steps;
                if outcome.status == GraspStatus::Held {
                    outcomes[i].status = GraspStatus::Unsettled;
                } else {
                    next.push(i);
                }
            }
        }
        pending = next;
    }
    outcomes
}

/// Simulates `specs` side by side in one pair of worlds, without checking the drops.
fn simulate_batch_once(
    model: &ObjectModel,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    specs: &[EpisodeSpec],
    lanes: usize,
) -> Vec<GraspOutcome> {
    let lanes = lanes.clamp(1, MAX_LANES);
    let closing_lanes = CLOSING_LANES_PER_LANE * lanes;
    let mut outcomes: Vec<Option<GraspOutcome>> = vec![None; specs.len()];
    let mut closing_world = new_world(physics, physics.dt_s, physics.substeps);
    let mut shaking_world = new_world(physics, physics.shake_dt_s, physics.shake_substeps);
    let mut closing: Slots = (0..closing_lanes).map(|_| None).collect();
    let mut shaking: Slots = (0..lanes).map(|_| None).collect();
    // Closed grasps waiting for a slot of the shaking world, in the order they closed.
    let mut waiting: std::collections::VecDeque<(usize, Box<Closed>)> = Default::default();
    let mut next = 0;
    loop {
        for (slot, entry) in closing.iter_mut().enumerate() {
            while entry.is_none() && next < specs.len() {
                match Episode::start(&mut closing_world, slot, model, hand, physics, &specs[next]) {
                    Ok(episode) => *entry = Some((next, episode)),
                    Err(outcome) => outcomes[next] = Some(outcome),
                }
                next += 1;
            }
        }
        for (slot, entry) in shaking.iter_mut().enumerate() {
            while entry.is_none() {
                let Some((i, grasp)) = waiting.pop_front() else {
                    break;
                };
                match Episode::resume(&mut shaking_world, slot, model, hand, physics, &grasp) {
                    Ok(episode) => *entry = Some((i, episode)),
                    Err(outcome) => outcomes[i] = Some(outcome),
                }
            }
        }
        if closing.iter().chain(&shaking).all(Option::is_none) {
            break;
        }
        // Both worlds step in the same pass, so that one's last few episodes run while the
        // other is full.
        step_slots(
            &mut closing_world,
            &mut closing,
            hand,
            physics,
            |i, left| match left {
                Progress::Done(outcome) => outcomes[i] = Some(outcome),
                Progress::Closed(grasp) => waiting.push_back((i, grasp)),
                Progress::Running => {}
            },
        );
        step_slots(
            &mut shaking_world,
            &mut shaking,
            hand,
            physics,
            |i, left| {
                if let Progress::Done(outcome) = left {
                    outcomes[i] = Some(outcome);
                }
            },
        );
    }
    outcomes
        .into_iter()
        .map(|o| o.expect("every episode ends with an outcome"))
        .collect()
}
