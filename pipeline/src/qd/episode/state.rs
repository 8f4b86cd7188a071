//! One episode as a state machine over the steps of a world: closing, then lift and shake.

use super::*;

/// One grasp to simulate: the grasp `object_from_hand` in the object's nominal frame (the hand
/// goes there in the world), the object placed at `world_from_object` (identity for the nominal
/// episode, a perturbed pose for a noisy replay), and the friction coefficient.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeSpec {
    /// The grasp, in the object's nominal frame.
    pub object_from_hand: Isometry3<f32>,
    /// Where the object is in the world.
    pub world_from_object: Isometry3<f32>,
    /// Friction coefficient of every contact.
    pub friction: f32,
    /// The shake stops, [`GraspStatus::Outclassed`], once the object has slipped this far (m):
    /// the grasp can no longer beat the elite it would replace. Infinite to shake to the end.
    pub slip_limit_m: f32,
}

impl EpisodeSpec {
    /// The grasp `object_from_hand` on the object at its nominal pose, shaken to the end.
    pub fn nominal(object_from_hand: Isometry3<f32>, friction: f32) -> Self {
        Self {
            object_from_hand,
            world_from_object: Isometry3::identity(),
            friction,
            slip_limit_m: f32::INFINITY,
        }
    }
}

/// Length of the hold at the end of the shake over which F is averaged (s).
pub(super) const HOLD_TIME_S: f32 = 0.1;

/// Where an episode is between two steps of its world.
pub(super) enum Phase {
    /// The fingers close; `step` steps of at most the closing time are done.
    Closing {
        step: u32,
        /// Widths of the last STALL_STEPS steps while both fingers pressed (a ring).
        pressed_widths: [f32; STALL_STEPS],
        pressed_steps: usize,
    },
    /// Lift, shake and hold with gravity on.
    Shaking {
        motion: Box<HandMotion>,
        hand_from_object0: Isometry3<f32>,
        /// Time since the lift began (s), at the start of the next step.
        t: f64,
        lost: u32,
        hold: u32,
        hold_force: f32,
    },
}

/// A grasp whose fingers have closed on the object, between the world that closes the hand
/// and the world that shakes it.
pub(super) struct Closed {
    pub(super) state: SceneState,
    pub(super) lab_from_hand: Isometry3<f32>,
    pub(super) slip_limit: f32,
    pub(super) outcome: GraspOutcome,
}

/// What a step did to an episode.
pub(super) enum Progress {
    /// It goes on in this world.
    Running,
    /// The fingers have closed on the object: the shake goes on in the shaking world.
    Closed(Box<Closed>),
    /// It is over.
    Done(GraspOutcome),
}

/// One grasp episode as a state machine over the steps of a world it may share with others:
/// [`Episode::start`] sets up the first closing step, [`Episode::resume`] the first shaking
/// step of a closed grasp, and [`Episode::after_step`] reads a step's result and sets up the
/// next one, until the outcome is known.
pub(super) struct Episode {
    pub(super) scene: Scene,
    /// The grasp: the hand's pose in the lab, where the object is at `world_from_object`.
    pub(super) lab_from_hand: Isometry3<f32>,
    pub(super) friction: f32,
    pub(super) slip_limit: f32,
    pub(super) phase: Phase,
    pub(super) outcome: GraspOutcome,
}

impl Episode {
    /// Runs the pre-checks; a grasp rejected by them returns its outcome, else its bodies are
    /// inserted in `slot` of `world`, ready for the first closing step.
    pub(super) fn start(
        world: &mut PhysicsWorld,
        slot: usize,
        model: &ObjectModel,
        hand: &PandaHand,
        physics: &PhysicsConfig,
        spec: &EpisodeSpec,
    ) -> Result<Self, GraspOutcome> {
        let lab_from_hand = spec.object_from_hand;
        let lab_from_object = &spec.world_from_object;
        let first = first_touch(model, hand, physics, spec).map_err(GraspOutcome::rejected)?;
        let opening = (hand.finger_travel() - (first - SWEEP_MARGIN).max(0.0)).max(0.0);
        let state = SceneState {
            hand_from_object: lab_from_hand.inverse() * lab_from_object,
            collision_shape: None,
            object_linvel: Vector3::zeros(),
            object_angvel: Vector3::zeros(),
            openings: [opening; 2],
            finger_closing_speed: hand.finger_speed_m_per_s,
            friction: spec.friction,
            closing: true,
        };
        let scene = Scene::insert(world, slot, model, hand, physics, &state);
        scene.drive(world, hand, false);
        scene.load(world, None);
        Ok(Self {
            scene,
            lab_from_hand,
            friction: spec.friction,
            slip_limit: spec.slip_limit_m,
            phase: Phase::Closing {
                step: 0,
                pressed_widths: [0.0; STALL_STEPS],
                pressed_steps: 0,
            },
            outcome: GraspOutcome {
                status: GraspStatus::NoContact,
                width_m: 0.0,
                contact: Point3::origin(),
                force_n: 0.0,
                slip_m: 0.0,
                steps: 0,
            },
        })
    }

    /// Inserts a closed grasp in `slot` of the shaking `world`, ready for the first step of
    /// its lift.
    pub(super) fn resume(
        world: &mut PhysicsWorld,
        slot: usize,
        model: &ObjectModel,
        hand: &PandaHand,
        physics: &PhysicsConfig,
        closed: &Closed,
    ) -> Result<Self, GraspOutcome> {
        let scene = Scene::insert(world, slot, model, hand, physics, &closed.state);
        let mut episode = Self {
            phase: Phase::Shaking {
                motion: Box::new(HandMotion::new(physics, &closed.lab_from_hand.rotation)),
                hand_from_object0: closed.state.hand_from_object,
                t: 0.0,
                lost: 0,
                hold: 0,
                hold_force: 0.0,
            },
            scene,
            lab_from_hand: closed.lab_from_hand,
            friction: closed.state.friction,
            slip_limit: closed.slip_limit,
            outcome: closed.outcome.clone(),
        };
        match episode.prepare_shake_step(world, hand, physics) {
            Some(outcome) => {
                episode.scene.remove(world);
                Err(outcome)
            }
            None => Ok(episode),
        }
    }

    /// Reads the result of the step the world just took and sets up the next one.
    pub(super) fn after_step(
        &mut self,
        world: &mut PhysicsWorld,
        hand: &PandaHand,
        physics: &PhysicsConfig,
    ) -> Progress {
        self.outcome.steps += 1;
        let scene = &self.scene;
        match &mut self.phase {
            Phase::Closing {
                step,
                pressed_widths,
                pressed_steps,
            } => {
                *step += 1;
                let q = scene.finger_openings(world);
                let both_press = scene.pressing(world, 0) && scene.pressing(world, 1);
                let width = q[0] + q[1];
                let close_steps = (physics.close_time_s / physics.dt_s).ceil() as u32;
                // Closed on nothing: the pads meet (a thin part squeezed at the impact can read
                // a small width for a step or two, but then it is pressed).
                let mut closed = width < MIN_WIDTH && !both_press;
                // Stalled: both fingers have pressed for STALL_STEPS steps and the opening
                // stayed within STALL_RANGE over them (the pair may still sway sideways with
                // the object). A window rather than a speed: the pressed opening trembles by a
                // tenth of a millimetre from step to step.
                if !closed {
                    if both_press {
                        pressed_widths[*pressed_steps % STALL_STEPS] = width;
                        *pressed_steps += 1;
                        if *pressed_steps >= STALL_STEPS {
                            let (lo, hi) = pressed_widths
                                .iter()
                                .fold((f32::MAX, f32::MIN), |(lo, hi), &w| (lo.min(w), hi.max(w)));
                            closed = hi - lo < STALL_RANGE;
                        }
                    } else {
                        *pressed_steps = 0;
                    }
                }
                if closed || *step >= close_steps {
                    return self.finish_closing(world, hand, physics);
                }
                scene.drive(world, hand, scene.pressing(world, 0));
                Progress::Running
            }
            Phase::Shaking {
                hand_from_object0,
                lost,
                ..
            } => {
                let hand_from_object = scene.palm_pose(world).inverse() * scene.object_pose(world);
                self.outcome.slip_m = self.outcome.slip_m.max(
                    (hand_from_object.translation.vector - hand_from_object0.translation.vector)
                        .norm(),
                );
                if scene.pressing(world, 0) || scene.pressing(world, 1) {
                    *lost = 0;
                } else {
                    *lost += 1;
                }
                // Lost after as long without contact as `lost_steps` closing steps last.
                let lost_steps = (physics.lost_steps as f32 * physics.dt_s / physics.shake_dt_s)
                    .ceil()
                    .max(1.0) as u32;
                if *lost >= lost_steps || self.outcome.slip_m > 0.1 {
                    self.outcome.status = GraspStatus::Dropped;
                    return Progress::Done(self.outcome.clone());
                }
                if self.outcome.slip_m >= self.slip_limit {
                    self.outcome.status = GraspStatus::Outclassed;
                    return Progress::Done(self.outcome.clone());
                }
                match self.prepare_shake_step(world, hand, physics) {
                    Some(outcome) => Progress::Done(outcome),
                    None => Progress::Running,
                }
            }
        }
    }

    /// The fingers have stopped: records width and p_g, and hands the grasp over to the
    /// shaking world (or ends the episode if the fingers do not hold it).
    pub(super) fn finish_closing(
        &mut self,
        world: &mut PhysicsWorld,
        hand: &PandaHand,
        physics: &PhysicsConfig,
    ) -> Progress {
        let scene = &self.scene;
        let q = scene.finger_openings(world);
        let width = q[0] + q[1];
        self.outcome.width_m = width;
        if width < MIN_WIDTH || !(scene.pressing(world, 0) && scene.pressing(world, 1)) {
            return Progress::Done(self.outcome.clone());
        }
        // p_g: the midpoint of the two fingers' mean contact points (so that a finger with more
        // contact points does not pull it to its side).
        let mut centroids = [Vector::ZERO; 2];
        let mut points = Vec::new();
        for (k, c) in centroids.iter_mut().enumerate() {
            points.clear();
            scene.contact_points(world, k, &mut points);
            if points.is_empty() {
                return Progress::Done(self.outcome.clone());
            }
            *c = points.iter().fold(Vector::ZERO, |a, p| a + *p) / points.len() as f32;
        }
        let mean = 0.5 * (centroids[0] + centroids[1]);
        self.outcome.contact = scene.object_pose(world).inverse() * point_from_vec(mean);
        if scene.penetration_anomaly(world, hand, physics) {
            self.outcome.status = GraspStatus::Anomaly;
            return Progress::Done(self.outcome.clone());
        }
        Progress::Closed(Box::new(Closed {
            state: scene.state(world, self.friction),
            lab_from_hand: self.lab_from_hand,
            slip_limit: self.slip_limit,
            outcome: self.outcome.clone(),
        }))
    }

    /// Sets up the next step of the lift and shake; after it, holds still for
    /// [`HOLD_TIME_S`] averaging F, then judges the grasp.
    pub(super) fn prepare_shake_step(
        &mut self,
        world: &mut PhysicsWorld,
        hand: &PandaHand,
        physics: &PhysicsConfig,
    ) -> Option<GraspOutcome> {
        let scene = &self.scene;
        let Phase::Shaking {
            motion,
            t,
            hold,
            hold_force,
            ..
        } = &mut self.phase
        else {
            return None;
        };
        // A grasp just carried into this world has no contacts yet, but it closed with both
        // fingers pressing.
        let driven_presses = *t == 0.0 || scene.pressing(world, 0);
        let dt = f64::from(physics.shake_dt_s);
        let hold_steps = (HOLD_TIME_S / physics.shake_dt_s).round().max(1.0) as u32;
        let frame = if *t < motion.duration_s() {
            let frame = motion.step(*t, dt);
            *t += dt;
            frame
        } else {
            if *hold > 0 {
                *hold_force += 0.5 * (scene.finger_force(world, 0) + scene.finger_force(world, 1));
            }
            *hold += 1;
            if *hold > hold_steps {
                let hold_force = *hold_force / hold_steps as f32;
                return Some(self.judge(world, hand, physics, hold_force));
            }
            motion.at_rest()
        };
        scene.drive(world, hand, driven_presses);
        scene.load(world, Some(&frame));
        None
    }

    /// The outcome after the hold: held if both fingers still press the object, with F the
    /// clamping force averaged over the hold (`hold_force`).
    pub(super) fn judge(
        &self,
        world: &PhysicsWorld,
        hand: &PandaHand,
        physics: &PhysicsConfig,
        hold_force: f32,
    ) -> GraspOutcome {
        let scene = &self.scene;
        let mut outcome = self.outcome.clone();
        let q = scene.finger_openings(world);
        let held = scene.pressing(world, 0) && scene.pressing(world, 1) && q[0] + q[1] > MIN_WIDTH;
        if !held {
            outcome.status = GraspStatus::Dropped;
        } else if scene.penetration_anomaly(world, hand, physics) {
            outcome.status = GraspStatus::Anomaly;
        } else {
            outcome.force_n = hold_force;
            outcome.status = GraspStatus::Held;
        }
        outcome
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qd::testutil::{box_mesh, object_from_mesh, top_down};

    /// Steps `world` and `episode` until the fingers have closed on the object.
    fn close(
        world: &mut PhysicsWorld,
        episode: &mut Episode,
        hand: &PandaHand,
        physics: &PhysicsConfig,
    ) -> Box<Closed> {
        loop {
            world.step();
            match episode.after_step(world, hand, physics) {
                Progress::Running => {}
                Progress::Closed(closed) => return closed,
                Progress::Done(outcome) => panic!("did not close: {outcome:?}"),
            }
        }
    }

    /// A slab out of the fingers' reach, at rest in the lab while the hand lifts and shakes
    /// (gravity off): seen from the hand it moves and turns by the frame's loads alone, and
    /// when the hand is back at its start orientation, lifted, the slab must be where it was
    /// in the lab, to the first-order error of loads evaluated once per step. Rapier turns it
    /// with its own gyroscopic torque; counting that torque again in the loads left it 0.27
    /// rad off at 1/60 s and 0.23 rad at 1/240 s. Loads read from the body before its first
    /// step (when rapier has not yet given it its colliders' mass) were zero for that step.
    #[test]
    fn a_body_turning_in_the_hand_frame_stays_put_in_the_lab() {
        // Three different moments of inertia, so that its gyroscopic torque is not zero.
        let object = object_from_mesh("slab", box_mesh(0.05, 0.02, 0.008), 500);
        let hand = PandaHand::default();
        // Beside the palm, 12 cm from the hand's origin (the TCP), tilted.
        let hand_from_object0 = Isometry3::from_parts(
            Translation3::new(0.12, 0.0, -0.02),
            UnitQuaternion::from_euler_angles(0.3, -0.7, 1.2),
        );
        // (angle off, distance off, largest turn relative to the hand) stepping at `dt`.
        let run = |dt: f32| {
            let physics = PhysicsConfig {
                gravity_m_per_s2: [0.0; 3],
                shake_dt_s: dt,
                ..PhysicsConfig::default()
            };
            let model = ObjectModel::new(&object, physics.density_kg_per_m3).unwrap();
            let mut world = new_world(&physics, physics.shake_dt_s, physics.shake_substeps);
            let state = SceneState {
                hand_from_object: hand_from_object0,
                collision_shape: None,
                object_linvel: Vector3::zeros(),
                object_angvel: Vector3::zeros(),
                openings: [hand.finger_travel(); 2],
                finger_closing_speed: 0.0,
                friction: 1.0,
                closing: false,
            };
            let scene = Scene::insert(&mut world, 0, &model, &hand, &physics, &state);
            let motion = HandMotion::new(&physics, &UnitQuaternion::identity());
            let mut t = 0.0;
            let mut turned: f32 = 0.0;
            while t < motion.duration_s() {
                scene.load(&mut world, Some(&motion.step(t, f64::from(dt))));
                world.step();
                t += f64::from(dt);
                let hand_from_object = scene.world_from_hand.inverse() * scene.object_pose(&world);
                turned = turned.max(
                    hand_from_object0
                        .rotation
                        .angle_to(&hand_from_object.rotation),
                );
                assert!(world.contact_pairs().all(|p| !p.has_any_active_contact()));
            }
            let lift = Vector3::new(0.0, 0.0, physics.lift_m);
            let expected = Translation3::from(-lift) * hand_from_object0;
            let got = scene.world_from_hand.inverse() * scene.object_pose(&world);
            (
                expected.rotation.angle_to(&got.rotation),
                (expected.translation.vector - got.translation.vector).norm(),
                turned,
            )
        };
        let (angle, offset, turned) = run(1.0 / 60.0);
        let (finer_angle, finer_offset, _) = run(1.0 / 240.0);
        // The hand turned it by the shake's 0.1 rad.
        assert!(turned > 0.08, "turned by {turned} rad relative to the hand");
        // Measured: 0.026 rad and 15 mm at 1/60 s, 0.0027 rad and 2.6 mm at 1/240 s.
        assert!(angle < 0.05, "{angle} rad off at 1/60 s");
        assert!(
            finer_angle < 0.3 * angle,
            "{finer_angle} rad off at 1/240 s"
        );
        assert!(offset < 0.03, "{offset} m off at 1/60 s");
        assert!(
            finer_offset < 0.3 * offset,
            "{finer_offset} m off at 1/240 s"
        );
        assert!(
            finer_angle < 0.005 && finer_offset < 0.004,
            "{finer_angle} rad, {finer_offset} m"
        );
    }

    /// A grasp carried from the closing world into the shaking world has no contacts there
    /// before its first step: the mirrored finger must still take the mean of the openings,
    /// not close a free step on the object (1.7 mm at 1/60 s, a shove that set the object
    /// rocking).
    #[test]
    fn a_closed_grasp_enters_the_shaking_world_without_a_closing_step() {
        let object = object_from_mesh("box", box_mesh(0.02, 0.05, 0.03), 3000);
        let physics = PhysicsConfig::default();
        let model = ObjectModel::new(&object, physics.density_kg_per_m3).unwrap();
        let hand = PandaHand::default();
        // Top down, closing across the 40 mm width, TCP 15 mm below the top face.
        let spec = EpisodeSpec::nominal(top_down(0.015, true), 1.0);
        let mut closing_world = new_world(&physics, physics.dt_s, physics.substeps);
        let mut episode = Episode::start(&mut closing_world, 0, &model, &hand, &physics, &spec)
            .unwrap_or_else(|outcome| panic!("rejected: {outcome:?}"));
        let closed = close(&mut closing_world, &mut episode, &hand, &physics);
        let mut shaking_world = new_world(&physics, physics.shake_dt_s, physics.shake_substeps);
        let resumed = Episode::resume(&mut shaking_world, 0, &model, &hand, &physics, &closed)
            .unwrap_or_else(|outcome| panic!("not resumed: {outcome:?}"));
        let scene = &resumed.scene;
        let [driven, mirrored] = scene.finger_openings(&shaking_world);
        let palm = shaking_world.bodies[scene.palm].position();
        let target = shaking_world.bodies[scene.fingers[1]].next_position();
        let target_opening = SIDES[1] * palm.inverse_transform_point(target.translation).y;
        let mean = 0.5 * (driven + mirrored);
        assert!(
            (target_opening - mean).abs() < 1e-5,
            "mirror target {target_opening} m, mean opening {mean} m"
        );
    }
}
