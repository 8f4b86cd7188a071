//! The offline labeler's lexicon: part names of common object categories, their synonyms, and a
//! geometric prototype for each part name.
//!
//! This is general knowledge about object categories (what their parts are called and roughly
//! what they look like), the same knowledge a language model brings; it is not a table of
//! answers for particular meshes. A category that is not in the lexicon gets the generic parts.

/// A geometric feature of a segment, each in [0, 1] (see [`super::offline`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Feature {
    /// Sticks out sideways from a round body.
    Appendage,
    /// The band around an open end of a hollow body.
    OpenEnd,
    /// The main body of a compact object, or the largest stretch along the main axis.
    Body,
    /// At an end of the main axis (not a middle stretch).
    End,
    /// Wide across the main axis compared with the other segments.
    Wide,
    /// Narrow across the main axis.
    Narrow,
    /// Flat: thin compared with its width.
    Flat,
    /// Thick compared with the other segments.
    Thick,
    /// Long along the main axis.
    Long,
    /// Short along the main axis.
    Short,
    /// Lines the rim of a through-hole a finger fits in (scissors' finger loops), compared with
    /// the other segments.
    Loop,
    /// Many points.
    Big,
    /// Its centre lies off the object's main axis, compared with its own width (a sprayer's
    /// nozzle, a knob beside the axis).
    OffAxis,
    /// Its centre lies on the object's main axis (a cap, a tip).
    OnAxis,
    /// Its cross-section narrows towards its outer end (jaws closing to their tip).
    Tapered,
}

/// A part name with its synonyms and geometric prototype (weights over [`Feature`]s).
#[derive(Clone, Copy, Debug)]
pub struct PartWord {
    /// The label used.
    pub name: &'static str,
    /// Other names of the same part.
    pub synonyms: &'static [&'static str],
    /// How a segment that is this part tends to look.
    pub prototype: &'static [(Feature, f32)],
}

use Feature::*;

const GRIP: &[(Feature, f32)] = &[
    (Appendage, 3.0),
    (Narrow, 1.0),
    (Long, 1.0),
    (Thick, 0.5),
    (End, 0.5),
];
/// A handle made of finger loops: the loops weigh as much as sticking out of a round body.
const LOOP_GRIP: &[(Feature, f32)] = &[
    (Loop, 3.0),
    (Narrow, 1.0),
    (Long, 1.0),
    (Thick, 0.5),
    (End, 0.5),
];
const BLADE: &[(Feature, f32)] = &[(Flat, 2.0), (Long, 0.5), (Wide, 0.5)];
const WIDE_END: &[(Feature, f32)] = &[(Wide, 2.0), (End, 1.0), (Thick, 0.3)];
const TINES: &[(Feature, f32)] = &[(Wide, 1.5), (Flat, 0.5), (End, 1.0)];
const SHAFT: &[(Feature, f32)] = &[(Narrow, 2.0), (Long, 1.0)];
const TIP: &[(Feature, f32)] = &[(Narrow, 1.0), (End, 1.0), (Short, 1.0)];
/// Jaws close towards their tip on the tool's axis beyond a pivot, where handles spread from it.
const JAWS: &[(Feature, f32)] = &[(Tapered, 2.0), (End, 1.0), (Narrow, 0.5), (OnAxis, 1.0)];
const BODY: &[(Feature, f32)] = &[(Body, 3.0), (Big, 1.0)];
/// A rim lines an open end (a mug's); a lid's rim is its wide flat plate.
const RIM: &[(Feature, f32)] = &[(OpenEnd, 3.0), (Wide, 1.0), (Flat, 1.0)];
/// A cap closes a neck: short, on the axis and narrower than the body it closes.
const CAP: &[(Feature, f32)] = &[(End, 1.0), (Short, 1.0), (Narrow, 0.5), (OnAxis, 1.0)];
const SPOUT: &[(Feature, f32)] = &[(Appendage, 1.0), (Short, 1.0)];
/// A head that sticks out to one side of the body's axis (a trigger sprayer's nozzle): lopsided,
/// flat across the axis where a screw cap is round.
const SPRAYER: &[(Feature, f32)] = &[(End, 1.0), (Short, 0.5), (OffAxis, 2.0), (Flat, 2.0)];

/// Every part name the lexicon knows.
pub const PARTS: &[PartWord] = &[
    PartWord {
        name: "handle",
        synonyms: &[
            "grip",
            "handgrip",
            "haft",
            "helve",
            "shank",
            "loop",
            "finger loop",
            "bow",
            "knob",
            "pull",
        ],
        prototype: GRIP,
    },
    PartWord {
        name: "blade",
        synonyms: &["cutting edge", "edge", "knife edge"],
        prototype: BLADE,
    },
    PartWord {
        name: "head",
        synonyms: &[
            "striking face",
            "face",
            "working end",
            "turner",
            "flipper",
            "hammerhead",
        ],
        prototype: WIDE_END,
    },
    PartWord {
        name: "bowl",
        synonyms: &["scoop", "spoon bowl", "cup"],
        prototype: WIDE_END,
    },
    PartWord {
        name: "tines",
        synonyms: &["prongs", "fork head", "teeth"],
        prototype: TINES,
    },
    PartWord {
        name: "shaft",
        synonyms: &["stem", "shank", "rod", "neck"],
        prototype: SHAFT,
    },
    PartWord {
        name: "tip",
        synonyms: &["point", "nib", "bit", "end"],
        prototype: TIP,
    },
    PartWord {
        name: "body",
        synonyms: &[
            "base",
            "container",
            "vessel",
            "barrel",
            "housing",
            "main body",
        ],
        prototype: BODY,
    },
    PartWord {
        name: "rim",
        synonyms: &["lip", "brim", "opening", "edge of the opening", "mouth"],
        prototype: RIM,
    },
    PartWord {
        name: "cap",
        synonyms: &["lid", "top", "cover"],
        prototype: CAP,
    },
    PartWord {
        name: "spout",
        synonyms: &["beak"],
        prototype: SPOUT,
    },
    PartWord {
        name: "sprayer",
        synonyms: &[
            "trigger sprayer",
            "spray head",
            "spray nozzle",
            "nozzle",
            "pump",
            "trigger",
        ],
        prototype: SPRAYER,
    },
    PartWord {
        name: "chuck",
        synonyms: &["drill chuck", "bit holder"],
        prototype: TIP,
    },
    PartWord {
        name: "jaws",
        synonyms: &["jaw", "nose"],
        prototype: JAWS,
    },
    PartWord {
        name: "bristles",
        synonyms: &["brush head"],
        prototype: WIDE_END,
    },
    PartWord {
        name: "neck",
        synonyms: &["throat"],
        prototype: SHAFT,
    },
];

/// A category: the names a user may give it and its part names (each in [`PARTS`]).
#[derive(Clone, Copy, Debug)]
pub struct Category {
    /// Names and aliases, lower case.
    pub names: &'static [&'static str],
    /// Its parts.
    pub parts: &'static [&'static str],
}

/// Common tools and kitchenware (including the twelve Table I objects of the paper).
pub const CATEGORIES: &[Category] = &[
    Category {
        names: &["mug", "cup", "teacup", "coffee cup", "tankard", "beer mug"],
        parts: &["handle", "body", "rim"],
    },
    Category {
        names: &[
            "pitcher",
            "jug",
            "pitcher base",
            "kettle",
            "teapot",
            "watering can",
            "measuring cup",
            "creamer",
        ],
        parts: &["handle", "body", "rim", "spout"],
    },
    Category {
        names: &["bowl", "basin", "dish", "salad bowl", "mixing bowl"],
        parts: &["rim", "body"],
    },
    Category {
        names: &[
            "glass",
            "tumbler",
            "vase",
            "jar",
            "can",
            "bucket",
            "pot",
            "plant pot",
            "flowerpot",
        ],
        parts: &["rim", "body", "handle"],
    },
    Category {
        names: &[
            "saucepan",
            "pan",
            "frying pan",
            "skillet",
            "wok",
            "casserole",
        ],
        parts: &["handle", "body", "rim"],
    },
    Category {
        names: &[
            "bottle",
            "water bottle",
            "flask",
            "thermos",
            "spray bottle",
            "squeeze bottle",
        ],
        parts: &["cap", "neck", "body", "sprayer"],
    },
    Category {
        names: &["lid", "pot lid", "pan lid", "cover"],
        parts: &["handle", "rim"],
    },
    Category {
        names: &[
            "knife",
            "kitchen knife",
            "chef knife",
            "butter knife",
            "cleaver",
            "scalpel",
            "box cutter",
            "utility knife",
            "dagger",
            "machete",
        ],
        parts: &["handle", "blade"],
    },
    Category {
        names: &["saw", "hacksaw", "handsaw"],
        parts: &["handle", "blade"],
    },
    Category {
        names: &["scissors", "shears", "scissor"],
        parts: &["handle", "blade"],
    },
    Category {
        names: &["fork", "pitchfork", "carving fork", "rake"],
        parts: &["handle", "tines"],
    },
    Category {
        names: &[
            "spoon",
            "teaspoon",
            "tablespoon",
            "ladle",
            "scoop",
            "measuring spoon",
        ],
        parts: &["handle", "bowl"],
    },
    Category {
        names: &[
            "spatula",
            "turner",
            "scraper",
            "putty knife",
            "trowel",
            "shovel",
            "spade",
            "paddle",
        ],
        parts: &["handle", "head"],
    },
    Category {
        names: &[
            "hammer",
            "mallet",
            "claw hammer",
            "sledgehammer",
            "axe",
            "hatchet",
            "pickaxe",
            "meat tenderizer",
        ],
        parts: &["handle", "head"],
    },
    Category {
        names: &["wrench", "spanner", "adjustable wrench"],
        parts: &["handle", "head"],
    },
    Category {
        names: &[
            "brush",
            "toothbrush",
            "paintbrush",
            "broom",
            "mop",
            "hairbrush",
        ],
        parts: &["handle", "bristles"],
    },
    Category {
        names: &[
            "whisk",
            "masher",
            "potato masher",
            "racket",
            "tennis racket",
            "fly swatter",
            "ice cream scoop",
            "magnifying glass",
        ],
        parts: &["handle", "head"],
    },
    Category {
        names: &[
            "screwdriver",
            "flat screwdriver",
            "phillips screwdriver",
            "awl",
            "chisel",
            "file",
        ],
        parts: &["handle", "shaft", "tip"],
    },
    Category {
        names: &[
            "powerdrill",
            "power drill",
            "drill",
            "cordless drill",
            "impact driver",
            "glue gun",
            "hair dryer",
            "spray gun",
        ],
        parts: &["handle", "body", "chuck"],
    },
    Category {
        names: &["pliers", "tongs", "tweezers", "clamp", "nutcracker"],
        parts: &["handle", "jaws"],
    },
    Category {
        names: &[
            "marker",
            "large marker",
            "pen",
            "pencil",
            "highlighter",
            "felt pen",
            "crayon",
            "glue stick",
        ],
        parts: &["cap", "body", "tip"],
    },
    Category {
        names: &["flashlight", "torch", "microphone"],
        parts: &["handle", "head"],
    },
    Category {
        names: &["umbrella", "cane", "walking stick"],
        parts: &["handle", "shaft", "tip"],
    },
    Category {
        names: &[
            "chopstick",
            "skewer",
            "stick",
            "rolling pin",
            "baton",
            "dowel",
        ],
        parts: &["handle", "tip"],
    },
];

/// The generic parts for a category the lexicon does not know.
pub const GENERIC_PARTS: &[&str] = &["handle", "head", "body", "rim", "cap"];

/// The lexicon entry of a part name (or a synonym of one).
pub fn part_word(label: &str) -> Option<&'static PartWord> {
    let l = super::normalize_label(label);
    PARTS
        .iter()
        .find(|p| p.name == l)
        .or_else(|| PARTS.iter().find(|p| p.synonyms.contains(&l.as_str())))
}

/// Categories (by their first name) held by finger loops: their handle is the part around the
/// through-holes the fingers go in, however flat and wide it is. (Elsewhere a through-hole can be
/// the working end, as a ring spanner's.)
const LOOP_HANDLED: &[&str] = &["scissors"];

/// How part `label` of an object of `category` tends to look: the part word's prototype, or the
/// finger-loop handle for a category held by its loops. `None` for a word the lexicon lacks.
pub fn prototype(category: Option<&Category>, label: &str) -> Option<&'static [(Feature, f32)]> {
    let word = part_word(label)?;
    let looped = category.is_some_and(|c| LOOP_HANDLED.contains(&c.names[0]));
    Some(if looped && word.name == "handle" {
        LOOP_GRIP
    } else {
        word.prototype
    })
}

/// The lexicon's name for a label: the part word it names (or its singular names), else the
/// normalised label itself.
fn canonical(label: &str) -> String {
    let l = super::normalize_label(label);
    let known = |x: &str| part_word(x).map(|p| p.name.to_owned());
    known(&l)
        .or_else(|| l.strip_suffix('s').and_then(known))
        .unwrap_or(l)
}

/// Whether two labels name the same part: equal, one a lexicon synonym of the other, or the
/// plural of one (`handles` and `handle`).
pub fn same_part(a: &str, b: &str) -> bool {
    let (a, b) = (canonical(a), canonical(b));
    a == b
        || PARTS.iter().any(|p| {
            let names = |x: &str| p.name == x || p.synonyms.contains(&x);
            names(&a) && names(&b)
        })
}

/// The category of an object name: the whole name, then its last word, then any word, matched
/// against the category names (case and punctuation ignored). `None` for an unknown category.
pub fn category_of(object_name: &str) -> Option<&'static Category> {
    let cleaned: String = object_name
        .to_lowercase()
        .chars()
        .map(|c| if c.is_alphanumeric() { c } else { ' ' })
        .collect();
    let words: Vec<&str> = cleaned.split_whitespace().collect();
    let whole = words.join(" ");
    let find = |w: &str| CATEGORIES.iter().find(|c| c.names.contains(&w));
    let singular = |w: &str| w.strip_suffix('s').map(str::to_owned);
    find(&whole)
        .or_else(|| {
            words
                .last()
                .and_then(|w| find(w).or_else(|| singular(w).and_then(|s| find(&s))))
        })
        .or_else(|| words.iter().rev().find_map(|w| find(w)))
}

/// The part names for an object name (the category's, or [`GENERIC_PARTS`]).
pub fn parts_for(object_name: &str) -> Vec<String> {
    category_of(object_name)
        .map(|c| c.parts)
        .unwrap_or(GENERIC_PARTS)
        .iter()
        .map(|s| (*s).to_owned())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_category_part_is_a_known_word() {
        for c in CATEGORIES {
            for p in c.parts {
                assert!(part_word(p).is_some(), "{p} of {:?}", c.names);
            }
        }
        for p in GENERIC_PARTS {
            assert!(part_word(p).is_some(), "{p}");
        }
    }

    #[test]
    fn names_match_categories() {
        assert_eq!(parts_for("Mug"), ["handle", "body", "rim"]);
        assert_eq!(parts_for("kitchen knife"), ["handle", "blade"]);
        assert_eq!(parts_for("claw hammers"), ["handle", "head"]);
        assert_eq!(parts_for("power-drill"), ["handle", "body", "chuck"]);
        assert_eq!(parts_for("zorblax"), GENERIC_PARTS);
        assert!(same_part("grip", "Handle"));
        assert!(same_part("lip", "rim"));
        assert!(!same_part("blade", "handle"));
        assert!(same_part("handles", "handle"));
        assert!(same_part("jaws", "jaw"));
        assert!(same_part("knob", "handle"));
        assert!(!same_part("cap", "sprayer"));
        assert_eq!(parts_for("skillet_lid"), ["handle", "rim"]);
    }
}
