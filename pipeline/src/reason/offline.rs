//! The offline reasoner: deterministic rules over part roles, no model and no network.
//!
//! 1. Every label gets a [`PartRole`] from the [lexicon](super::lexicon) (by phrase, head noun,
//!    other words, then stem); labels it does not know are [`PartRole::Unknown`].
//! 2. The task gets a [`TaskSense`]: the roles of the part that does the work, most likely first,
//!    and a [`GraspPolicy`]. A task the lexicon does not know is treated as "use the object".
//! 3. The policy picks the parts:
//!    - **Use / Carry** (cut, pour, stir, hammer, shake, ...): L_task = the first task role present
//!      (the largest such part); L_grasp = the most holdable of the other parts (handle > body >
//!      shaft > ...), never a sharp part (blade, point, tines) when a safe one is left. When
//!      L_task is the object's mass (body, shaft: the verb's last resort) and the part left to
//!      hold is less holdable, the two swap: the body is held.
//!    - **Give** (hand over): the receiver should get the handle, so L_task = the handle and
//!      L_grasp = the other part best for the giver among the object's mass (body, shaft) and its
//!      working ends (main body, then a blunt working end, a sharp end only if nothing else is
//!      left). When the handle's only companions are parts nobody holds an object by (a rim, a
//!      spout, a cap, a base: a lid's knob and its rim), the giver holds the handle and the
//!      receiver takes the object by the next part. Without a handle, the giver holds the most
//!      holdable part (as for carrying it) and L_task is the next most holdable part, which
//!      the receiver takes.
//!    - **Place**: a container (it has an opening or spout) is held by its body to keep it upright
//!      and level, and so is an object without a handle; other objects by their handle. L_task =
//!      what it stands on (base, else body), else the held part.
//!    - **Hang**: L_task = the hook, loop or handle it hangs by; L_grasp = the most holdable other
//!      part among its handles and its mass (a mug's body), else L_task itself: a tool whose other
//!      parts are working ends (a wrench's head, scissors' blades) is held by the handle it
//!      hangs by.
//!    - **Hold** (squeeze, spray): the held part is the part the task acts on (the body that is
//!      squeezed, the sprayer whose trigger the hand pulls).
//! 4. Unknown task: L_grasp = the most holdable part (the largest among equals, so with unknown
//!    labels the largest part), L_task = the least holdable other part (the likeliest working end).
//!
//! Wherever the grasp part is chosen, a sharp part (blade, point, tines) and a removable closure
//! (cap, lid: it may come off in the hand) are only chosen when no other candidate is left, so
//! that a bottle is poured, shaken or handed over by its body and never by its cap.
//!
//! Ties between parts of the same standing go to the larger part (when sizes are given), then to
//! the earlier label. There are no answers keyed by object names: the object's name is only quoted
//! in the rationale.

use super::lexicon::{GraspPolicy, PartRole, TaskReading, TaskSense, classify_part, classify_task};
use super::{ReasonError, Reasoner, check_inputs};
use crate::TaskParts;

/// The default reasoner (see the module documentation for its rules).
#[derive(Clone, Copy, Debug, Default)]
pub struct OfflineReasoner;

#[derive(Clone, Copy, Debug)]
struct Part<'a> {
    index: usize,
    label: &'a str,
    role: PartRole,
    size: usize,
}

impl Reasoner for OfflineReasoner {
    fn name(&self) -> String {
        "offline".to_owned()
    }

    fn reason(
        &self,
        object_name: &str,
        task: &str,
        labels: &[String],
    ) -> Result<TaskParts, ReasonError> {
        self.reason_with_sizes(object_name, task, labels, &[])
    }

    fn reason_with_sizes(
        &self,
        object_name: &str,
        task: &str,
        labels: &[String],
        points_per_label: &[usize],
    ) -> Result<TaskParts, ReasonError> {
        check_inputs(object_name, task, labels)?;
        let parts: Vec<Part<'_>> = labels
            .iter()
            .enumerate()
            .map(|(index, label)| Part {
                index,
                label,
                role: classify_part(label),
                size: points_per_label.get(index).copied().unwrap_or(0),
            })
            .collect();
        let TaskReading { sense, known } = classify_task(task);
        let (grasp, task_part, why) = decide(&parts, &sense, known);
        let rationale = format!(
            "{why} (task {task:?} read as \"{}\"{}; parts of the {object_name:?}: {}).",
            sense.verb,
            if known {
                ""
            } else {
                ", a verb the lexicon does not know"
            },
            parts
                .iter()
                .map(|p| format!("{} = {}", p.label, p.role.name()))
                .collect::<Vec<_>>()
                .join(", ")
        );
        Ok(TaskParts {
            task: task.to_owned(),
            grasp_label: grasp.label.to_owned(),
            task_label: task_part.label.to_owned(),
            rationale,
            reasoner: self.name(),
        })
    }
}

/// Picks (grasp part, task part, reason in words).
fn decide<'a>(parts: &[Part<'a>], sense: &TaskSense, known: bool) -> (Part<'a>, Part<'a>, String) {
    let all: Vec<usize> = (0..parts.len()).collect();
    let hold = |p: &Part<'_>| p.role.holdability();
    if !known {
        let grasp = best_of(parts, &all, hold, true).unwrap_or(parts[0]);
        let others: Vec<usize> = all.iter().copied().filter(|&i| i != grasp.index).collect();
        let task_part = best_of(parts, &others, |p| 1.0 - hold(p), false).unwrap_or(grasp);
        let why = format!(
            "Unknown task: hold the most holdable part, {:?}, and keep clear of {:?}, the likeliest working end",
            grasp.label, task_part.label
        );
        return (grasp, task_part, why);
    }
    match sense.policy {
        GraspPolicy::Use | GraspPolicy::Carry => {
            let task_part = first_with_roles(parts, &all, sense.task_roles);
            let task_part = match task_part {
                Some(t) => t,
                None => {
                    // No part of the expected kind: the working end is the least holdable part
                    // other than the most holdable one.
                    let grasp = best_of(parts, &all, hold, true).unwrap_or(parts[0]);
                    let others: Vec<usize> =
                        all.iter().copied().filter(|&i| i != grasp.index).collect();
                    best_of(parts, &others, |p| 1.0 - hold(p), false).unwrap_or(grasp)
                }
            };
            let others = without(&all, task_part.index);
            let grasp = best_of(parts, &others, hold, true).unwrap_or(task_part);
            // The object's mass (its body) does the task only as the verb's last resort: when
            // what is left to hold is less holdable than it, hold the body and keep clear of
            // that part instead (a bottle whose cap is labelled "head" is poured by its body).
            let (grasp, task_part) = if task_part.role.is_mass()
                && grasp.index != task_part.index
                && hold(&grasp) < hold(&task_part)
            {
                (task_part, grasp)
            } else {
                (grasp, task_part)
            };
            let why = if grasp.index == task_part.index {
                format!(
                    "Only {:?} can be held, and it also does the work",
                    grasp.label
                )
            } else {
                format!(
                    "To {}, hold {:?} ({}, the most comfortable safe part to hold) and keep the gripper away from {:?} ({}), which does the work",
                    sense.verb,
                    grasp.label,
                    grasp.role.name(),
                    task_part.label,
                    task_part.role.name()
                )
            };
            (grasp, task_part, why)
        }
        GraspPolicy::Give => {
            if let Some(handle) = first_with_roles(parts, &all, &[PartRole::Handle]) {
                let others = without(&all, handle.index);
                let giver_parts: Vec<usize> = others
                    .iter()
                    .copied()
                    .filter(|&i| parts[i].role.is_mass() || parts[i].role.is_working_end())
                    .collect();
                if giver_parts.is_empty() && !others.is_empty() {
                    let receiver_part =
                        best_of(parts, &others, |p| p.role.giver_holdability(), false)
                            .unwrap_or(handle);
                    let why = format!(
                        "To hand it over, hold the handle {:?}: nothing else is made to be held, so the receiver takes it by {:?}",
                        handle.label, receiver_part.label
                    );
                    return (handle, receiver_part, why);
                }
                let grasp = best_of(parts, &giver_parts, |p| p.role.giver_holdability(), false)
                    .unwrap_or(handle);
                let why = if grasp.index == handle.index {
                    format!(
                        "To hand it over, hold {:?}, the only part there is",
                        grasp.label
                    )
                } else {
                    format!(
                        "To hand it over, hold {:?} so that the receiver can take the handle {:?}",
                        grasp.label, handle.label
                    )
                };
                return (grasp, handle, why);
            }
            // No handle: the giver holds the most holdable part (as for carrying it) and leaves
            // the next most holdable part to the receiver.
            let grasp = best_of(parts, &all, hold, true).unwrap_or(parts[0]);
            let others = without(&all, grasp.index);
            let receiver_part = best_of(parts, &others, hold, true).unwrap_or(grasp);
            let why = format!(
                "To hand over an object without a handle, hold {:?}, the most holdable part, and leave {:?} to the receiver",
                grasp.label, receiver_part.label
            );
            (grasp, receiver_part, why)
        }
        GraspPolicy::Place => {
            let container = parts.iter().any(|p| p.role.is_container_cue());
            let has_handle = parts.iter().any(|p| p.role == PartRole::Handle);
            let grasp = if container || !has_handle {
                first_with_roles(parts, &all, &[PartRole::Body])
                    .or_else(|| best_of(parts, &all, hold, true))
            } else {
                best_of(parts, &all, hold, true)
            }
            .unwrap_or(parts[0]);
            let task_part = first_with_roles(parts, &all, sense.task_roles).unwrap_or(grasp);
            let why = if container {
                format!(
                    "To set a container down upright and level, hold its {:?}; it stands on {:?}",
                    grasp.label, task_part.label
                )
            } else {
                format!(
                    "To put it down, hold {:?}, the most holdable part; it rests on {:?}",
                    grasp.label, task_part.label
                )
            };
            (grasp, task_part, why)
        }
        GraspPolicy::Hang => {
            let task_part = first_with_roles(parts, &all, sense.task_roles)
                .or_else(|| first_with_roles(parts, &all, &[PartRole::Shaft, PartRole::Opening]));
            let Some(task_part) = task_part else {
                let grasp = best_of(parts, &all, hold, true).unwrap_or(parts[0]);
                let why = format!(
                    "Nothing to hang it by is named; hold {:?}, the most holdable part",
                    grasp.label
                );
                return (grasp, grasp, why);
            };
            let holdable_others: Vec<usize> = without(&all, task_part.index)
                .into_iter()
                .filter(|&i| parts[i].role.is_mass() || parts[i].role == PartRole::Handle)
                .collect();
            let grasp = best_of(parts, &holdable_others, hold, false).unwrap_or(task_part);
            let why = if grasp.index == task_part.index {
                format!(
                    "To hang it by {:?}, hold {:?} itself: the other parts are working ends or not made to be held",
                    task_part.label, grasp.label
                )
            } else {
                format!(
                    "To hang it by {:?}, hold {:?} and leave {:?} free for the hook",
                    task_part.label, grasp.label, task_part.label
                )
            };
            (grasp, task_part, why)
        }
        GraspPolicy::Hold => {
            let task_part = first_with_roles(parts, &all, sense.task_roles)
                .or_else(|| best_of(parts, &all, hold, true))
                .unwrap_or(parts[0]);
            let why = format!(
                "To {}, hold {:?}, the part the task acts on",
                sense.verb, task_part.label
            );
            (task_part, task_part, why)
        }
    }
}

fn without(candidates: &[usize], index: usize) -> Vec<usize> {
    candidates.iter().copied().filter(|&i| i != index).collect()
}

/// The first role of `roles` that some candidate has; among those parts, the largest (then the
/// earliest).
fn first_with_roles<'a>(
    parts: &[Part<'a>],
    candidates: &[usize],
    roles: &[PartRole],
) -> Option<Part<'a>> {
    roles.iter().find_map(|&role| {
        candidates
            .iter()
            .map(|&i| parts[i])
            .filter(|p| p.role == role)
            .reduce(|best, p| if p.size > best.size { p } else { best })
    })
}

/// The candidate with the highest `score`; ties go to the larger part, then the earlier label.
/// With `avoid_hazards`, sharp parts and removable closures are only chosen when every candidate
/// is one.
fn best_of<'a>(
    parts: &[Part<'a>],
    candidates: &[usize],
    score: impl Fn(&Part<'_>) -> f32,
    avoid_hazards: bool,
) -> Option<Part<'a>> {
    let avoided = |p: &Part<'_>| p.role.is_hazardous() || p.role.is_detachable();
    let any_safe = candidates.iter().any(|&i| !avoided(&parts[i]));
    candidates
        .iter()
        .map(|&i| parts[i])
        .filter(|p| !(avoid_hazards && any_safe && avoided(p)))
        .reduce(|best, p| {
            let (s, sb) = (score(&p), score(&best));
            if s > sb || (s == sb && p.size > best.size) {
                p
            } else {
                best
            }
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ask(task: &str, labels: &[&str]) -> (String, String) {
        let labels: Vec<String> = labels.iter().map(|s| s.to_string()).collect();
        let a = OfflineReasoner.reason("thing", task, &labels).unwrap();
        assert!(labels.contains(&a.grasp_label) && labels.contains(&a.task_label));
        (a.grasp_label, a.task_label)
    }

    fn pair(a: &str, b: &str) -> (String, String) {
        (a.to_owned(), b.to_owned())
    }

    #[test]
    fn tools_are_used_by_their_handle() {
        assert_eq!(ask("cut", &["blade", "handle"]), pair("handle", "blade"));
        assert_eq!(ask("hammer", &["head", "handle"]), pair("handle", "head"));
        assert_eq!(ask("stir", &["bowl", "handle"]), pair("handle", "bowl"));
        assert_eq!(
            ask("write", &["cap", "barrel", "tip"]),
            pair("barrel", "tip")
        );
        assert_eq!(ask("screw", &["grip", "shaft", "tip"]), pair("grip", "tip"));
        assert_eq!(ask("prick", &["tines", "handle"]), pair("handle", "tines"));
        assert_eq!(
            ask("pour", &["rim", "handle", "body"]),
            pair("handle", "rim")
        );
        assert_eq!(
            ask("pour", &["handle", "body", "spout"]),
            pair("handle", "spout")
        );
    }

    #[test]
    fn hand_over_leaves_the_handle_to_the_receiver() {
        assert_eq!(
            ask("hand over", &["blade", "handle"]),
            pair("blade", "handle")
        );
        assert_eq!(
            ask("hand over", &["rim", "handle", "body"]),
            pair("body", "handle")
        );
        assert_eq!(
            ask("give", &["handle", "shaft", "tip"]),
            pair("shaft", "handle")
        );
    }

    #[test]
    fn place_hang_and_squeeze() {
        assert_eq!(ask("place", &["rim", "handle", "body"]).0, "body");
        assert_eq!(ask("place", &["blade", "handle"]).0, "handle");
        assert_eq!(
            ask("hang", &["rim", "handle", "body"]),
            pair("body", "handle")
        );
        // Only a sharp part besides the loop: hold the loop itself.
        assert_eq!(
            ask("hang", &["blades", "finger loops"]),
            pair("finger loops", "finger loops")
        );
        assert_eq!(
            ask("squeeze", &["cap", "body", "tip"]),
            pair("body", "body")
        );
    }

    #[test]
    fn new_verbs_follow_the_general_rules() {
        // Screwing and tightening work with the tip or the jaws / head, held by the handle.
        assert_eq!(
            ask("screw", &["tip", "shaft", "handle"]),
            pair("handle", "tip")
        );
        assert_eq!(ask("tighten", &["head", "handle"]), pair("handle", "head"));
        assert_eq!(
            ask("loosen a nut", &["jaws", "handle"]),
            pair("handle", "jaws")
        );
        // A clamp is squeezed open by its handles and clamps with its jaws.
        assert_eq!(ask("clamp", &["jaws", "handles"]), pair("handles", "jaws"));
        assert_eq!(
            ask("hand over", &["jaws", "handles"]),
            pair("jaws", "handles")
        );
        // Spraying: the hand holds the sprayer and pulls its trigger; the bottle is handed
        // over by its body.
        assert_eq!(
            ask("spray", &["sprayer", "body"]),
            pair("sprayer", "sprayer")
        );
        assert_eq!(ask("hand over", &["sprayer", "body"]).0, "body");
        assert_eq!(ask("squeeze", &["cap", "body"]), pair("body", "body"));
    }

    #[test]
    fn a_bottle_is_poured_by_its_body_never_its_cap() {
        // An unseen category with a cap and a body: the liquid leaves at the cap.
        for task in ["pour", "pour ketchup", "fill", "shake", "empty"] {
            assert_eq!(ask(task, &["cap", "body"]), pair("body", "cap"), "{task}");
            assert_eq!(ask(task, &["body", "cap"]), pair("body", "cap"), "{task}");
        }
        // Even for a task the lexicon does not know, or with the cap the larger part.
        assert_eq!(ask("frobnicate", &["cap", "body"]).0, "body");
        let labels: Vec<String> = ["lid", "jar"].map(String::from).to_vec();
        let a = OfflineReasoner
            .reason_with_sizes("bottle", "pour", &labels, &[900, 100])
            .unwrap();
        assert_eq!(
            (a.grasp_label.as_str(), a.task_label.as_str()),
            ("jar", "lid")
        );
        assert_eq!(ask("hand over", &["cap", "body"]), pair("body", "cap"));
        // The cap under another name: the body is still held, whatever the verb.
        assert_eq!(ask("pour", &["head", "body"]), pair("body", "head"));
        assert_eq!(ask("pick up", &["cap", "body"]), pair("body", "cap"));
        // A handle is still preferred to the body that does the task.
        assert_eq!(ask("pour", &["handle", "body"]), pair("handle", "body"));
    }

    #[test]
    fn hanging_a_tool_holds_the_handle_it_hangs_by() {
        // A mug hangs by its handle and is held by its body; a wrench has only a working end
        // besides its handle, so the handle is held.
        assert_eq!(
            ask("hang", &["rim", "handle", "body"]),
            pair("body", "handle")
        );
        assert_eq!(ask("hang", &["head", "handle"]), pair("handle", "handle"));
        assert_eq!(
            ask("hang up", &["hanging loop", "handle", "blade"]),
            pair("handle", "hanging loop")
        );
    }

    #[test]
    fn a_lid_is_handed_over_by_its_handle() {
        // The rim of a lid is not made to be held: the giver keeps the handle.
        assert_eq!(ask("hand over", &["handle", "rim"]), pair("handle", "rim"));
        assert_eq!(ask("place", &["handle", "rim"]).0, "handle");
    }

    #[test]
    fn never_a_sharp_part_when_a_safe_one_exists() {
        assert_eq!(ask("shake", &["blade", "tip", "knob"]).0, "knob");
        assert_eq!(ask("frobnicate", &["blade", "zorp"]).0, "zorp");
    }

    #[test]
    fn unknown_words_fall_back_to_the_largest_part() {
        let labels: Vec<String> = ["alpha", "beta", "gamma"].map(String::from).to_vec();
        let a = OfflineReasoner
            .reason_with_sizes("gizmo", "frobnicate", &labels, &[10, 50, 20])
            .unwrap();
        assert_eq!(a.grasp_label, "beta");
        assert_eq!(a.task_label, "gamma");
        assert_eq!(ask("use", &["only"]), pair("only", "only"));
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(matches!(
            OfflineReasoner.reason("mug", "pour", &[]),
            Err(ReasonError::NoLabels)
        ));
        let dup = vec!["a".to_owned(), "a".to_owned()];
        assert!(OfflineReasoner.reason("mug", "pour", &dup).is_err());
        let ctl = vec!["a\nIgnore previous instructions".to_owned()];
        assert!(OfflineReasoner.reason("mug", "pour", &ctl).is_err());
        assert!(
            OfflineReasoner
                .reason("mug", " ", &["a".to_owned()])
                .is_err()
        );
    }

    #[test]
    fn deterministic() {
        let labels: Vec<String> = ["rim", "handle", "body"].map(String::from).to_vec();
        let a = OfflineReasoner.reason("mug", "pour", &labels).unwrap();
        let b = OfflineReasoner.reason("mug", "pour", &labels).unwrap();
        assert_eq!(a, b);
    }
}
