//! The offline reasoner's lexicon: part names -> part roles, task verbs -> what the task asks.
//!
//! Everything here is about ROLES, never about objects: a label is classified by the words it is
//! made of ("handle", "grip", "finger loop" are all [`PartRole::Handle`]; "blade", "cutting edge"
//! are [`PartRole::Blade`]), and a task verb names the roles of the part that does the work, in
//! order of preference, and how the grasp relates to it ([`GraspPolicy`]). Words are normalised
//! (lower case, `_`/`-` as spaces, simple plurals removed) and unknown words are matched by stem
//! (a shared prefix of at least four letters, or a word that starts with a lexicon word).

/// What a part of an object is for, as far as grasping and tasks are concerned.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum PartRole {
    /// Made to be held: handle, grip, hilt, haft, knob, finger loops.
    Handle,
    /// A connecting rod between a handle and a working end: shaft, stem, neck, shank.
    Shaft,
    /// The main mass or outer wall: body, barrel, housing, casing, wall, side.
    Body,
    /// The open top of a container: rim, lip, brim, mouth, opening.
    Opening,
    /// Where liquid leaves a container: spout, nozzle, beak.
    Spout,
    /// A cutting part: blade, cutting edge, cutter.
    Blade,
    /// Blunt gripping ends that close on a workpiece: the jaws of a clamp, a wrench or pliers.
    Jaw,
    /// A sharp or narrow working end: tip, point, nib, bit, chuck, needle.
    Point,
    /// Prongs of a fork: tines, prongs, teeth.
    Tines,
    /// A striking or pressing head: head, face, claw, peen.
    Head,
    /// A hollow that holds material: bowl, scoop, cavity, interior.
    Bowl,
    /// A flat blunt working plate: paddle, turner, flipper, spatula head.
    Paddle,
    /// Made to hang the object by: hook, hanging loop, hole, eyelet.
    Hook,
    /// A removable top: lid, cap, cover, stopper.
    Lid,
    /// What the object stands on: base, bottom, foot, stand.
    Base,
    /// A control worked by the hand that holds it: trigger, button, switch, a spray bottle's
    /// sprayer or pump.
    Trigger,
    /// A label the lexicon does not know.
    Unknown,
}

impl PartRole {
    /// How comfortable and safe this part is to hold while USING the object, in [0, 1].
    pub fn holdability(self) -> f32 {
        match self {
            Self::Handle => 1.0,
            Self::Body => 0.6,
            Self::Shaft => 0.55,
            Self::Trigger => 0.5,
            Self::Unknown => 0.4,
            Self::Lid | Self::Base | Self::Head | Self::Paddle | Self::Hook | Self::Jaw => 0.3,
            Self::Bowl => 0.25,
            Self::Opening => 0.2,
            Self::Spout => 0.1,
            Self::Blade | Self::Point | Self::Tines => 0.05,
        }
    }

    /// How suitable this part is for the GIVER to hold when handing the object over, so that the
    /// receiver gets the handle, in [0, 1]: the main mass first, then a blunt working end, and a
    /// sharp end only when nothing else is left (a knife is handed over by its blade, held flat
    /// with the edge away from the receiver's hand).
    pub fn giver_holdability(self) -> f32 {
        match self {
            Self::Body => 0.9,
            Self::Head | Self::Bowl | Self::Paddle | Self::Jaw => 0.8,
            Self::Shaft => 0.7,
            Self::Unknown => 0.6,
            Self::Lid | Self::Base => 0.5,
            Self::Opening => 0.4,
            Self::Blade | Self::Point | Self::Tines | Self::Hook => 0.3,
            Self::Spout | Self::Trigger => 0.2,
            Self::Handle => 0.0,
        }
    }

    /// Sharp parts that a hand (or a gripper next to a hand) should avoid when there is a choice.
    pub fn is_hazardous(self) -> bool {
        matches!(self, Self::Blade | Self::Point | Self::Tines)
    }

    /// Parts that tell that the object is a container (it has an opening to keep upright).
    pub fn is_container_cue(self) -> bool {
        matches!(self, Self::Opening | Self::Spout)
    }

    /// A removable closure (cap, lid, stopper): it may come off or open in the hand, so the
    /// object is never held by it while another part is left.
    pub fn is_detachable(self) -> bool {
        self == Self::Lid
    }

    /// The end of a tool that does the work on something else (blade, point, tines, jaws, a
    /// head, a bowl or a paddle): a part that a giver can hold so that the receiver gets the
    /// handle, and that is not held to hang the object up.
    pub fn is_working_end(self) -> bool {
        matches!(
            self,
            Self::Blade
                | Self::Point
                | Self::Tines
                | Self::Jaw
                | Self::Head
                | Self::Bowl
                | Self::Paddle
        )
    }

    /// Parts of the object's own mass or frame that carry no function of their own (body, shaft,
    /// an unknown part), which a hand can hold whatever the task.
    pub fn is_mass(self) -> bool {
        matches!(self, Self::Body | Self::Shaft | Self::Unknown)
    }

    /// Lower-case name, as used in rationales and documentation.
    pub fn name(self) -> &'static str {
        match self {
            Self::Handle => "handle",
            Self::Shaft => "shaft",
            Self::Body => "body",
            Self::Opening => "opening",
            Self::Spout => "spout",
            Self::Blade => "blade",
            Self::Jaw => "jaw",
            Self::Point => "point",
            Self::Tines => "tines",
            Self::Head => "head",
            Self::Bowl => "bowl",
            Self::Paddle => "paddle",
            Self::Hook => "hook",
            Self::Lid => "lid",
            Self::Base => "base",
            Self::Trigger => "trigger",
            Self::Unknown => "unknown",
        }
    }
}

/// Part words and phrases (singular, normalised) and their role. Phrases are matched before
/// single words; a label is classified by its whole text, then by its last word (the head noun),
/// then by its other words from right to left, then by stem.
pub const PART_LEXICON: &[(&str, PartRole)] = &[
    // Phrases first: modifiers that change the role of the head noun.
    ("finger loop", PartRole::Handle),
    ("finger hole", PartRole::Handle),
    ("finger ring", PartRole::Handle),
    ("thumb loop", PartRole::Handle),
    ("thumb hole", PartRole::Handle),
    ("hanging loop", PartRole::Hook),
    ("hanging hole", PartRole::Hook),
    ("hang hole", PartRole::Hook),
    ("cutting edge", PartRole::Blade),
    ("sharp edge", PartRole::Blade),
    ("serrated edge", PartRole::Blade),
    ("knife edge", PartRole::Blade),
    ("spatula head", PartRole::Paddle),
    ("spatula blade", PartRole::Paddle),
    ("turner head", PartRole::Paddle),
    ("fork head", PartRole::Tines),
    ("striking face", PartRole::Head),
    ("hammer head", PartRole::Head),
    ("drill bit", PartRole::Point),
    ("writing tip", PartRole::Point),
    ("marker tip", PartRole::Point),
    ("pen tip", PartRole::Point),
    ("pointed end", PartRole::Point),
    ("sharp end", PartRole::Point),
    ("working end", PartRole::Point),
    ("main body", PartRole::Body),
    ("outer wall", PartRole::Body),
    ("outer surface", PartRole::Body),
    ("side wall", PartRole::Body),
    // Single words.
    ("handle", PartRole::Handle),
    ("grip", PartRole::Handle),
    ("handgrip", PartRole::Handle),
    ("hilt", PartRole::Handle),
    ("haft", PartRole::Handle),
    ("helve", PartRole::Handle),
    ("knob", PartRole::Handle),
    ("holder", PartRole::Handle),
    ("bow", PartRole::Handle),
    ("shaft", PartRole::Shaft),
    ("stem", PartRole::Shaft),
    ("neck", PartRole::Shaft),
    ("shank", PartRole::Shaft),
    ("rod", PartRole::Shaft),
    ("tang", PartRole::Shaft),
    ("arm", PartRole::Shaft),
    ("body", PartRole::Body),
    ("barrel", PartRole::Body),
    ("housing", PartRole::Body),
    ("casing", PartRole::Body),
    ("case", PartRole::Body),
    ("shell", PartRole::Body),
    ("container", PartRole::Body),
    ("vessel", PartRole::Body),
    ("jar", PartRole::Body),
    ("wall", PartRole::Body),
    ("side", PartRole::Body),
    ("exterior", PartRole::Body),
    ("frame", PartRole::Body),
    ("motor", PartRole::Body),
    ("tube", PartRole::Body),
    ("cylinder", PartRole::Body),
    ("middle", PartRole::Body),
    ("center", PartRole::Body),
    ("centre", PartRole::Body),
    ("rim", PartRole::Opening),
    ("lip", PartRole::Opening),
    ("brim", PartRole::Opening),
    ("mouth", PartRole::Opening),
    ("opening", PartRole::Opening),
    ("top", PartRole::Opening),
    ("edge", PartRole::Opening),
    ("spout", PartRole::Spout),
    ("nozzle", PartRole::Spout),
    ("beak", PartRole::Spout),
    ("blade", PartRole::Blade),
    ("jaw", PartRole::Jaw),
    ("cutter", PartRole::Blade),
    ("serration", PartRole::Blade),
    ("saw", PartRole::Blade),
    ("tip", PartRole::Point),
    ("point", PartRole::Point),
    ("nib", PartRole::Point),
    ("bit", PartRole::Point),
    ("chuck", PartRole::Point),
    ("needle", PartRole::Point),
    ("apex", PartRole::Point),
    ("end", PartRole::Point),
    ("tine", PartRole::Tines),
    ("prong", PartRole::Tines),
    ("tooth", PartRole::Tines),
    ("teeth", PartRole::Tines),
    ("head", PartRole::Head),
    ("face", PartRole::Head),
    ("claw", PartRole::Head),
    ("peen", PartRole::Head),
    ("poll", PartRole::Head),
    ("mallet", PartRole::Head),
    ("bristle", PartRole::Head),
    ("brush", PartRole::Head),
    ("bowl", PartRole::Bowl),
    ("scoop", PartRole::Bowl),
    ("ladle", PartRole::Bowl),
    ("basin", PartRole::Bowl),
    ("cavity", PartRole::Bowl),
    ("interior", PartRole::Bowl),
    ("inside", PartRole::Bowl),
    ("hollow", PartRole::Bowl),
    ("dish", PartRole::Bowl),
    ("cup", PartRole::Bowl),
    ("paddle", PartRole::Paddle),
    ("turner", PartRole::Paddle),
    ("flipper", PartRole::Paddle),
    ("spreader", PartRole::Paddle),
    ("spatula", PartRole::Paddle),
    ("plate", PartRole::Paddle),
    ("hook", PartRole::Hook),
    ("loop", PartRole::Hook),
    ("hole", PartRole::Hook),
    ("eyelet", PartRole::Hook),
    ("eye", PartRole::Hook),
    ("ring", PartRole::Hook),
    ("hanger", PartRole::Hook),
    ("lanyard", PartRole::Hook),
    ("lid", PartRole::Lid),
    ("cap", PartRole::Lid),
    ("cover", PartRole::Lid),
    ("stopper", PartRole::Lid),
    ("cork", PartRole::Lid),
    ("base", PartRole::Base),
    ("bottom", PartRole::Base),
    ("foot", PartRole::Base),
    ("feet", PartRole::Base),
    ("stand", PartRole::Base),
    ("underside", PartRole::Base),
    ("sole", PartRole::Base),
    ("trigger", PartRole::Trigger),
    ("button", PartRole::Trigger),
    ("switch", PartRole::Trigger),
    ("sprayer", PartRole::Trigger),
    ("pump", PartRole::Trigger),
    ("dispenser", PartRole::Trigger),
];

/// How the part to hold relates to the part that does the task.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GraspPolicy {
    /// The robot uses the object: hold the most holdable part that is not the working part, and
    /// never a sharp part when a safe one exists.
    Use,
    /// The robot gives the object to a person: the receiver should get the handle, so the giver
    /// holds the part that is not the handle (the main mass first); without a handle, the giver
    /// holds the part that leaves the most holdable part free for the receiver.
    Give,
    /// The robot sets the object down: a container (it has an opening) is held by its body so that
    /// it stays upright and level; other objects by their handle; the task part is what it stands on.
    Place,
    /// The robot hangs the object up by its hook, loop or handle: hold another, safe part.
    Hang,
    /// The task acts on the held part itself (squeeze), or the holding hand works a control on
    /// it (spray: the sprayer's trigger): hold that part.
    Hold,
    /// The robot moves the object around (lift, carry, shake): hold the handle, else the body.
    Carry,
}

/// A task verb: the roles of the part that does the work (most likely first) and the policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TaskSense {
    /// The canonical verb, e.g. `"cut"`.
    pub verb: &'static str,
    /// Roles of the task part, in order of preference.
    pub task_roles: &'static [PartRole],
    /// How to pick the grasp part.
    pub policy: GraspPolicy,
}

use PartRole as R;

const CUT: &[PartRole] = &[R::Blade, R::Jaw, R::Tines, R::Point, R::Opening];
// A container's liquid leaves (or enters) at its spout, opening or the cap closing it, never at
// the body the hand holds.
const POUR: &[PartRole] = &[R::Spout, R::Opening, R::Lid, R::Bowl, R::Body];
const FILL: &[PartRole] = &[R::Opening, R::Lid, R::Bowl, R::Spout, R::Body];
const SCOOP: &[PartRole] = &[R::Bowl, R::Paddle, R::Opening, R::Head, R::Tines, R::Body];
const STIR: &[PartRole] = &[
    R::Bowl,
    R::Paddle,
    R::Head,
    R::Tines,
    R::Blade,
    R::Point,
    R::Shaft,
];
const SHAKE: &[PartRole] = &[
    R::Opening,
    R::Lid,
    R::Bowl,
    R::Body,
    R::Head,
    R::Paddle,
    R::Blade,
    R::Tines,
    R::Point,
];
const STRIKE: &[PartRole] = &[R::Head, R::Base, R::Paddle, R::Body];
const PRESS: &[PartRole] = &[R::Head, R::Paddle, R::Base, R::Point, R::Body];
const SCREW: &[PartRole] = &[R::Point, R::Blade, R::Jaw, R::Shaft, R::Head];
const CLAMP: &[PartRole] = &[R::Jaw, R::Head, R::Point, R::Tines, R::Blade];
const SPRAY: &[PartRole] = &[R::Trigger, R::Spout, R::Handle];
const PRICK: &[PartRole] = &[R::Tines, R::Point, R::Blade, R::Head];
const INSERT: &[PartRole] = &[R::Point, R::Blade, R::Tines, R::Shaft, R::Head, R::Lid];
const WRITE: &[PartRole] = &[R::Point, R::Lid, R::Head];
const FLIP: &[PartRole] = &[R::Paddle, R::Blade, R::Head, R::Bowl, R::Tines];
const SQUEEZE: &[PartRole] = &[R::Body, R::Handle, R::Shaft, R::Unknown];
const HANG: &[PartRole] = &[R::Hook, R::Handle];
const GIVE: &[PartRole] = &[R::Handle, R::Shaft, R::Body];
const PLACE: &[PartRole] = &[R::Base, R::Body];
const OPEN: &[PartRole] = &[R::Lid, R::Opening];
const DRINK: &[PartRole] = &[R::Opening, R::Spout, R::Bowl];
const EAT: &[PartRole] = &[R::Bowl, R::Tines, R::Point, R::Blade];
const BRUSH: &[PartRole] = &[R::Head, R::Paddle, R::Point];
const CARRY: &[PartRole] = &[R::Body, R::Base];

/// Task verbs and phrases (normalised) with their sense. Several words share a sense; phrases
/// ("hand over") are matched before single words.
pub const TASK_LEXICON: &[(&str, TaskSense)] = &[
    ("hand over", sense("hand over", GIVE, GraspPolicy::Give)),
    ("handover", sense("hand over", GIVE, GraspPolicy::Give)),
    ("hand", sense("hand over", GIVE, GraspPolicy::Give)),
    ("give", sense("hand over", GIVE, GraspPolicy::Give)),
    ("pass", sense("hand over", GIVE, GraspPolicy::Give)),
    ("offer", sense("hand over", GIVE, GraspPolicy::Give)),
    ("deliver", sense("hand over", GIVE, GraspPolicy::Give)),
    ("put down", sense("place", PLACE, GraspPolicy::Place)),
    ("set down", sense("place", PLACE, GraspPolicy::Place)),
    ("put away", sense("place", PLACE, GraspPolicy::Place)),
    ("place", sense("place", PLACE, GraspPolicy::Place)),
    ("put", sense("place", PLACE, GraspPolicy::Place)),
    ("set", sense("place", PLACE, GraspPolicy::Place)),
    ("store", sense("place", PLACE, GraspPolicy::Place)),
    ("stack", sense("place", PLACE, GraspPolicy::Place)),
    ("lay", sense("place", PLACE, GraspPolicy::Place)),
    ("position", sense("place", PLACE, GraspPolicy::Place)),
    ("hang up", sense("hang", HANG, GraspPolicy::Hang)),
    ("hang", sense("hang", HANG, GraspPolicy::Hang)),
    ("hook", sense("hang", HANG, GraspPolicy::Hang)),
    ("cut", sense("cut", CUT, GraspPolicy::Use)),
    ("slice", sense("cut", CUT, GraspPolicy::Use)),
    ("chop", sense("cut", CUT, GraspPolicy::Use)),
    ("carve", sense("cut", CUT, GraspPolicy::Use)),
    ("saw", sense("cut", CUT, GraspPolicy::Use)),
    ("trim", sense("cut", CUT, GraspPolicy::Use)),
    ("snip", sense("cut", CUT, GraspPolicy::Use)),
    ("shear", sense("cut", CUT, GraspPolicy::Use)),
    ("dice", sense("cut", CUT, GraspPolicy::Use)),
    ("peel", sense("cut", CUT, GraspPolicy::Use)),
    ("pour", sense("pour", POUR, GraspPolicy::Use)),
    ("decant", sense("pour", POUR, GraspPolicy::Use)),
    ("empty", sense("pour", POUR, GraspPolicy::Use)),
    ("serve", sense("pour", POUR, GraspPolicy::Use)),
    ("fill", sense("fill", FILL, GraspPolicy::Use)),
    ("refill", sense("fill", FILL, GraspPolicy::Use)),
    ("load", sense("fill", FILL, GraspPolicy::Use)),
    ("scoop", sense("scoop", SCOOP, GraspPolicy::Use)),
    ("ladle", sense("scoop", SCOOP, GraspPolicy::Use)),
    ("dig", sense("scoop", SCOOP, GraspPolicy::Use)),
    ("spoon", sense("scoop", SCOOP, GraspPolicy::Use)),
    ("stir", sense("stir", STIR, GraspPolicy::Use)),
    ("mix", sense("stir", STIR, GraspPolicy::Use)),
    ("whisk", sense("stir", STIR, GraspPolicy::Use)),
    ("blend", sense("stir", STIR, GraspPolicy::Use)),
    ("beat", sense("stir", STIR, GraspPolicy::Use)),
    ("shake", sense("shake", SHAKE, GraspPolicy::Carry)),
    ("wave", sense("shake", SHAKE, GraspPolicy::Carry)),
    ("swing", sense("shake", SHAKE, GraspPolicy::Carry)),
    ("rattle", sense("shake", SHAKE, GraspPolicy::Carry)),
    ("hammer", sense("hammer", STRIKE, GraspPolicy::Use)),
    ("pound", sense("hammer", STRIKE, GraspPolicy::Use)),
    ("strike", sense("hammer", STRIKE, GraspPolicy::Use)),
    ("hit", sense("hammer", STRIKE, GraspPolicy::Use)),
    ("nail", sense("hammer", STRIKE, GraspPolicy::Use)),
    ("knock", sense("hammer", STRIKE, GraspPolicy::Use)),
    ("bang", sense("hammer", STRIKE, GraspPolicy::Use)),
    ("tap", sense("hammer", STRIKE, GraspPolicy::Use)),
    ("smash", sense("hammer", STRIKE, GraspPolicy::Use)),
    ("press", sense("press", PRESS, GraspPolicy::Use)),
    ("push", sense("press", PRESS, GraspPolicy::Use)),
    ("crush", sense("press", PRESS, GraspPolicy::Use)),
    ("flatten", sense("press", PRESS, GraspPolicy::Use)),
    ("stamp", sense("press", PRESS, GraspPolicy::Use)),
    ("mash", sense("press", PRESS, GraspPolicy::Use)),
    ("screw", sense("screw", SCREW, GraspPolicy::Use)),
    ("unscrew", sense("screw", SCREW, GraspPolicy::Use)),
    ("drill", sense("screw", SCREW, GraspPolicy::Use)),
    ("bore", sense("screw", SCREW, GraspPolicy::Use)),
    ("tighten", sense("screw", SCREW, GraspPolicy::Use)),
    ("loosen", sense("screw", SCREW, GraspPolicy::Use)),
    ("pry", sense("screw", SCREW, GraspPolicy::Use)),
    ("prick", sense("prick", PRICK, GraspPolicy::Use)),
    ("pierce", sense("prick", PRICK, GraspPolicy::Use)),
    ("stab", sense("prick", PRICK, GraspPolicy::Use)),
    ("poke", sense("prick", PRICK, GraspPolicy::Use)),
    ("skewer", sense("prick", PRICK, GraspPolicy::Use)),
    ("spear", sense("prick", PRICK, GraspPolicy::Use)),
    ("puncture", sense("prick", PRICK, GraspPolicy::Use)),
    ("insert", sense("insert", INSERT, GraspPolicy::Use)),
    ("plug", sense("insert", INSERT, GraspPolicy::Use)),
    ("thread", sense("insert", INSERT, GraspPolicy::Use)),
    ("stick", sense("insert", INSERT, GraspPolicy::Use)),
    ("write", sense("write", WRITE, GraspPolicy::Use)),
    ("draw", sense("write", WRITE, GraspPolicy::Use)),
    ("mark", sense("write", WRITE, GraspPolicy::Use)),
    ("sketch", sense("write", WRITE, GraspPolicy::Use)),
    ("sign", sense("write", WRITE, GraspPolicy::Use)),
    ("highlight", sense("write", WRITE, GraspPolicy::Use)),
    ("label", sense("write", WRITE, GraspPolicy::Use)),
    ("turn over", sense("flip", FLIP, GraspPolicy::Use)),
    ("flip", sense("flip", FLIP, GraspPolicy::Use)),
    ("spread", sense("flip", FLIP, GraspPolicy::Use)),
    ("scrape", sense("flip", FLIP, GraspPolicy::Use)),
    ("lift", sense("flip", FLIP, GraspPolicy::Use)),
    ("fry", sense("flip", FLIP, GraspPolicy::Use)),
    ("clamp", sense("clamp", CLAMP, GraspPolicy::Use)),
    ("clip", sense("clamp", CLAMP, GraspPolicy::Use)),
    ("pinch", sense("clamp", CLAMP, GraspPolicy::Use)),
    ("fasten", sense("clamp", CLAMP, GraspPolicy::Use)),
    ("secure", sense("clamp", CLAMP, GraspPolicy::Use)),
    ("spray", sense("spray", SPRAY, GraspPolicy::Hold)),
    ("spritz", sense("spray", SPRAY, GraspPolicy::Hold)),
    ("squirt", sense("spray", SPRAY, GraspPolicy::Hold)),
    ("mist", sense("spray", SPRAY, GraspPolicy::Hold)),
    ("dispense", sense("spray", SPRAY, GraspPolicy::Hold)),
    ("squeeze", sense("squeeze", SQUEEZE, GraspPolicy::Hold)),
    ("squash", sense("squeeze", SQUEEZE, GraspPolicy::Hold)),
    ("compress", sense("squeeze", SQUEEZE, GraspPolicy::Hold)),
    ("open", sense("open", OPEN, GraspPolicy::Use)),
    ("close", sense("open", OPEN, GraspPolicy::Use)),
    ("uncap", sense("open", OPEN, GraspPolicy::Use)),
    ("drink", sense("drink", DRINK, GraspPolicy::Use)),
    ("sip", sense("drink", DRINK, GraspPolicy::Use)),
    ("eat", sense("eat", EAT, GraspPolicy::Use)),
    ("feed", sense("eat", EAT, GraspPolicy::Use)),
    ("taste", sense("eat", EAT, GraspPolicy::Use)),
    ("brush", sense("brush", BRUSH, GraspPolicy::Use)),
    ("paint", sense("brush", BRUSH, GraspPolicy::Use)),
    ("sweep", sense("brush", BRUSH, GraspPolicy::Use)),
    ("wipe", sense("brush", BRUSH, GraspPolicy::Use)),
    ("pick up", sense("carry", CARRY, GraspPolicy::Carry)),
    ("carry", sense("carry", CARRY, GraspPolicy::Carry)),
    ("move", sense("carry", CARRY, GraspPolicy::Carry)),
    ("transport", sense("carry", CARRY, GraspPolicy::Carry)),
    ("hold", sense("carry", CARRY, GraspPolicy::Carry)),
    ("grab", sense("carry", CARRY, GraspPolicy::Carry)),
    ("take", sense("carry", CARRY, GraspPolicy::Carry)),
    ("fetch", sense("carry", CARRY, GraspPolicy::Carry)),
    ("bring", sense("carry", CARRY, GraspPolicy::Carry)),
    ("throw", sense("carry", CARRY, GraspPolicy::Carry)),
    ("toss", sense("carry", CARRY, GraspPolicy::Carry)),
];

const fn sense(
    verb: &'static str,
    task_roles: &'static [PartRole],
    policy: GraspPolicy,
) -> TaskSense {
    TaskSense {
        verb,
        task_roles,
        policy,
    }
}

/// The sense given to a task the lexicon cannot place: using the object, where the part that is
/// not held does the work (see the offline reasoner's fallback).
pub const UNKNOWN_TASK: TaskSense = TaskSense {
    verb: "use",
    task_roles: &[],
    policy: GraspPolicy::Use,
};

/// Lower case, `_`/`-`/punctuation as spaces, words separated by one space.
pub fn normalise(text: &str) -> Vec<String> {
    text.to_lowercase()
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(str::to_owned)
        .collect()
}

/// A word in singular form (simple English plurals only: "blades" -> "blade", "tines" -> "tine",
/// "brushes" -> "brush"). Words without a known plural ending are returned unchanged.
pub fn singular(word: &str) -> String {
    if word.len() > 4 && word.ends_with("ies") {
        return format!("{}y", &word[..word.len() - 3]);
    }
    for suffix in ["ches", "shes", "sses", "xes"] {
        if word.len() > suffix.len() + 1 && word.ends_with(suffix) {
            return word[..word.len() - 2].to_owned();
        }
    }
    if word.len() > 3 && word.ends_with('s') && !word.ends_with("ss") {
        return word[..word.len() - 1].to_owned();
    }
    word.to_owned()
}

/// Verb stems to try for a word: the word itself, then without -ing/-ed/-s with the usual
/// spelling fixes ("cutting" -> "cut", "poured" -> "pour", "writing" -> "write").
pub fn verb_candidates(word: &str) -> Vec<String> {
    let mut out = vec![word.to_owned()];
    let mut push = |s: String| {
        if s.len() >= 2 && !out.contains(&s) {
            out.push(s);
        }
    };
    for suffix in ["ing", "ed", "es", "s", "er", "ion"] {
        if let Some(stem) = word.strip_suffix(suffix) {
            push(stem.to_owned());
            push(format!("{stem}e"));
            let b = stem.as_bytes();
            if b.len() >= 2 && b[b.len() - 1] == b[b.len() - 2] {
                push(stem[..stem.len() - 1].to_owned());
            }
        }
    }
    out
}

/// Whether two words share a stem: one starts with the other (at least four letters), or they
/// share a prefix of at least five letters.
pub fn same_stem(a: &str, b: &str) -> bool {
    let common = a.chars().zip(b.chars()).take_while(|(x, y)| x == y).count();
    let shorter = a.chars().count().min(b.chars().count());
    (common == shorter && shorter >= 4) || common >= 5
}

/// The role of a part label: by phrase, by head noun, by other words, then by stem.
pub fn classify_part(label: &str) -> PartRole {
    let words: Vec<String> = normalise(label).iter().map(|w| singular(w)).collect();
    if words.is_empty() {
        return PartRole::Unknown;
    }
    let lookup = |key: &str| {
        PART_LEXICON
            .iter()
            .find(|(k, _)| *k == key)
            .map(|&(_, r)| r)
    };
    let joined = words.join(" ");
    if let Some(r) = lookup(&joined) {
        return r;
    }
    // Adjacent word pairs, right to left ("the finger loop of the left blade" -> "left blade").
    for pair in words.windows(2).rev() {
        if let Some(r) = lookup(&pair.join(" ")) {
            return r;
        }
    }
    for word in words.iter().rev() {
        if let Some(r) = lookup(word) {
            return r;
        }
    }
    for word in words.iter().rev() {
        if let Some(&(_, r)) = PART_LEXICON
            .iter()
            .find(|(k, _)| !k.contains(' ') && same_stem(word, k))
        {
            return r;
        }
    }
    PartRole::Unknown
}

/// A task as the lexicon reads it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskReading {
    /// Its sense ([`UNKNOWN_TASK`] when nothing matched).
    pub sense: TaskSense,
    /// Whether the lexicon knew it.
    pub known: bool,
}

/// The sense of a task: by phrase, then by word (verb stems), then by stem similarity;
/// [`UNKNOWN_TASK`] when nothing matches.
pub fn classify_task(task: &str) -> TaskReading {
    let (sense, known) = classify_task_words(task);
    TaskReading { sense, known }
}

fn classify_task_words(task: &str) -> (TaskSense, bool) {
    let words = normalise(task);
    let lookup = |key: &str| {
        TASK_LEXICON
            .iter()
            .find(|(k, _)| *k == key)
            .map(|&(_, s)| s)
    };
    if words.is_empty() {
        return (UNKNOWN_TASK, false);
    }
    if let Some(s) = lookup(&words.join(" ")) {
        return (s, true);
    }
    for pair in words.windows(2) {
        if let Some(s) = lookup(&pair.join(" ")) {
            return (s, true);
        }
    }
    // The first word that is a verb of the lexicon ("pour water into a glass" -> pour).
    for word in &words {
        for candidate in verb_candidates(word) {
            if let Some(s) = lookup(&candidate) {
                return (s, true);
            }
        }
    }
    for word in &words {
        if let Some(&(_, s)) = TASK_LEXICON
            .iter()
            .find(|(k, _)| !k.contains(' ') && same_stem(word, k))
        {
            return (s, true);
        }
    }
    (UNKNOWN_TASK, false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_by_phrase_word_and_stem() {
        assert_eq!(classify_part("handle"), PartRole::Handle);
        assert_eq!(classify_part("Handles"), PartRole::Handle);
        assert_eq!(classify_part("finger_loops"), PartRole::Handle);
        assert_eq!(classify_part("hanging loop"), PartRole::Hook);
        assert_eq!(classify_part("cutting edge"), PartRole::Blade);
        assert_eq!(classify_part("blades"), PartRole::Blade);
        assert_eq!(classify_part("fork tines"), PartRole::Tines);
        assert_eq!(classify_part("spatula head"), PartRole::Paddle);
        assert_eq!(classify_part("hammer head"), PartRole::Head);
        assert_eq!(classify_part("upper rim"), PartRole::Opening);
        // Stems: "handlebar" starts with "handle"; "gripping surface" -> "grip".
        assert_eq!(classify_part("handlebar"), PartRole::Handle);
        assert_eq!(classify_part("gripping"), PartRole::Handle);
        assert_eq!(classify_part("zzyzx"), PartRole::Unknown);
        assert_eq!(classify_part(""), PartRole::Unknown);
    }

    #[test]
    fn tasks_by_phrase_verb_and_stem() {
        assert_eq!(classify_task("hand over").sense.policy, GraspPolicy::Give);
        assert_eq!(classify_task("Hand-over").sense.policy, GraspPolicy::Give);
        assert_eq!(classify_task("cutting").sense.verb, "cut");
        assert_eq!(classify_task("poured").sense.verb, "pour");
        assert_eq!(classify_task("writing").sense.verb, "write");
        assert_eq!(classify_task("stirring the soup").sense.verb, "stir");
        assert_eq!(classify_task("pour water into a glass").sense.verb, "pour");
        assert_eq!(classify_task("hammering").sense.verb, "hammer");
        let TaskReading { sense: s, known } = classify_task("juggle");
        assert!(!known);
        assert_eq!(s, UNKNOWN_TASK);
    }

    #[test]
    fn plurals() {
        assert_eq!(singular("tines"), "tine");
        assert_eq!(singular("brushes"), "brush");
        assert_eq!(singular("glass"), "glass");
        assert_eq!(singular("bodies"), "body");
        assert_eq!(singular("bus"), "bus");
    }
}
