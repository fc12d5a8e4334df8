//! Tests of the decision parser/serializer: one case per violation, round trips, and a mutation fuzz.

use super::*;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

const STOP_JSON: &str = r#"{"subtask": "stop at the door", "action": "STOP"}"#;

fn valid_move() -> String {
    "<think>I moved forward about 1.0 meters. I see <obj>sofa|[120,540]</obj> and again \
     <prev_obj>red lamp|[300,200]</prev_obj>; go to <target>door|[500,620]</target>.</think>\n\
     {\"subtask\": \"go to the door\", \"action\": \"MOVE\", \"target\": {\"label\": \"door\", \"point\": [500, 620]}}"
        .to_owned()
}

fn code(text: &str) -> &'static str {
    match parse_decision(text) {
        Ok(_) => "ok",
        Err(e) => e.code(),
    }
}

#[test]
fn parses_a_move_decision() {
    let d = parse_decision(&valid_move()).unwrap();
    assert_eq!(d.subtask, "go to the door");
    assert_eq!(
        d.action,
        Action::Move {
            target: Target {
                label: "door".into(),
                point: [500, 620]
            }
        }
    );
    assert_eq!(
        d.groundings,
        vec![
            Grounding {
                kind: GroundingKind::Obj,
                label: "sofa".into(),
                point: [120, 540]
            },
            Grounding {
                kind: GroundingKind::PrevObj,
                label: "red lamp".into(),
                point: [300, 200]
            },
            Grounding {
                kind: GroundingKind::Target,
                label: "door".into(),
                point: [500, 620]
            },
        ]
    );
    assert!(d.think.starts_with("I moved forward"));
    assert_eq!(d.evidence().count(), 2);
    assert_eq!(d.target().map(|t| t.point), Some([500, 620]));
}

#[test]
fn parses_turn_and_stop_decisions() {
    let t = "<think>Nothing ahead.</think>{\"subtask\": \"s\", \"action\": \"TURN\", \"direction\": \"around\"}";
    let d = parse_decision(t).unwrap();
    assert_eq!(
        d.action,
        Action::Turn {
            direction: TurnDirection::Around,
            target: None
        }
    );
    let t = "<think>Hall <target>Hallway.|[ 10 , 0999 ]</target></think>\n{\"subtask\": \"s\", \"action\": \"TURN\", \
             \"target\": {\"point\": [10, 999], \"label\": \"hallway\"}, \"direction\": \"left\"}";
    let d = parse_decision(t).unwrap();
    assert_eq!(
        d.action,
        Action::Turn {
            direction: TurnDirection::Left,
            target: Some(Target {
                label: "hallway".into(),
                point: [10, 999]
            })
        }
    );
    assert_eq!(d.groundings[0].label, "Hallway.");
    let d = parse_decision(&format!(
        "  \n<think>done, a < b and <objx> is text</think>\n\n{STOP_JSON}\n  "
    ))
    .unwrap();
    assert_eq!(d.action, Action::Stop);
    assert!(d.groundings.is_empty());
    // Pretty-printed JSON is fine.
    let pretty = "<think>x <target>door|[0,1000]</target></think>{\n  \"subtask\": \"s\",\n  \"action\": \"MOVE\",\n  \
                  \"target\": {\"label\": \"door\", \"point\": [0, 1000]}\n}";
    assert_eq!(code(pretty), "ok");
}

#[test]
fn every_violation_has_its_own_reason() {
    let th = |body: &str, json: &str| format!("<think>{body}</think>\n{json}");
    let mv = |label: &str, point: &str| {
        format!(
            "{{\"subtask\": \"s\", \"action\": \"MOVE\", \"target\": {{\"label\": \"{label}\", \"point\": {point}}}}}"
        )
    };
    let cases: Vec<(String, &str)> = vec![
        ("".into(), "empty"),
        (" \n\t".into(), "empty"),
        (STOP_JSON.into(), "missing_think"),
        (format!("hello {}", th("x", STOP_JSON)), "leading_text"),
        ("<think>abc".into(), "unclosed_think"),
        (format!("<think>a<think>b</think></think>{STOP_JSON}"), "multiple_think"),
        (format!("<think>a</think><think>b</think>{STOP_JSON}"), "multiple_think"),
        (format!("{}<think>b</think>", th("a", STOP_JSON)), "multiple_think"),
        (th(" \n ", STOP_JSON), "empty_think"),
        (th("<obj>a<obj>b|[1,2]</obj></obj>", STOP_JSON), "nested_tag"),
        (th("<obj>a|[1,2]", STOP_JSON), "unclosed_tag"),
        ("<think>x <obj>a|[1,2]".into(), "unclosed_tag"),
        (th("<obj>a|[1,2]</prev_obj>", STOP_JSON), "unclosed_tag"),
        (th("a|[1,2]</obj>", STOP_JSON), "unexpected_closing_tag"),
        (th("<obj>a [1,2]</obj>", STOP_JSON), "missing_separator"),
        (th("<obj> |[1,2]</obj>", STOP_JSON), "empty_label"),
        (th("<obj>...|[1,2]</obj>", STOP_JSON), "empty_label"),
        (th("<obj>a|[1;2]</obj>", STOP_JSON), "bad_point"),
        (th("<obj>a|[1,2,3]</obj>", STOP_JSON), "bad_point"),
        (th("<obj>a|[-1,2]</obj>", STOP_JSON), "bad_point"),
        (th("<obj>a|[1.5,2]</obj>", STOP_JSON), "bad_point"),
        (th("<obj>a|1,2</obj>", STOP_JSON), "bad_point"),
        (th("<obj>a|[,2]</obj>", STOP_JSON), "bad_point"),
        (th("<obj>a|[1001,2]</obj>", STOP_JSON), "coordinate_out_of_range"),
        (
            th("<obj>a|[1,99999999999999999999999]</obj>", STOP_JSON),
            "coordinate_out_of_range",
        ),
        (th("x", ""), "missing_json"),
        (th("x", "  \n "), "missing_json"),
        (th("x", "hello"), "not_json_object"),
        (th("x", "[1, 2]"), "not_json_object"),
        (th("x", r#"{"subtask": "a", "action": "STOP""#), "invalid_json"),
        (
            th("x", r#"{"subtask": "a", "action": "STOP", "action": "MOVE"}"#),
            "invalid_json",
        ),
        (th("x", &format!("{STOP_JSON}{STOP_JSON}")), "multiple_json"),
        (th("x", &format!("{STOP_JSON} ok")), "trailing_text"),
        (th("x", r#"{"subtask": "a"}"#), "missing_key"),
        (th("x", r#"{"action": "STOP"}"#), "missing_key"),
        (
            th("x", r#"{"subtask": "a", "action": "STOP", "foo": 1}"#),
            "unknown_key",
        ),
        (
            th(
                "x <target>d|[1,2]</target>",
                r#"{"subtask": "a", "action": "MOVE", "direction": "left", "target": {"label": "d", "point": [1, 2]}}"#,
            ),
            "unknown_key",
        ),
        (th("x", r#"{"subtask": 1, "action": "STOP"}"#), "wrong_type"),
        (th("x", r#"{"subtask": "a", "action": ["STOP"]}"#), "wrong_type"),
        (th("x", r#"{"subtask": "  ", "action": "STOP"}"#), "empty_subtask"),
        (th("x", r#"{"subtask": "a", "action": "move"}"#), "unknown_action"),
        (
            th("x", r#"{"subtask": "a", "action": "TURN", "direction": "up"}"#),
            "unknown_direction",
        ),
        (th("x", r#"{"subtask": "a", "action": "TURN"}"#), "missing_key"),
        (
            th(
                "x",
                r#"{"subtask": "a", "action": "TURN", "direction": "left", "target": null}"#,
            ),
            "wrong_type",
        ),
        (
            th(
                "x",
                r#"{"subtask": "a", "action": "STOP", "target": {"label": "d", "point": [1, 2]}}"#,
            ),
            "stop_with_target",
        ),
        (th("x", r#"{"subtask": "a", "action": "MOVE"}"#), "missing_key"),
        (
            th(
                "x",
                r#"{"subtask": "a", "action": "MOVE", "target": {"label": "d", "point": [1, 2], "z": 0}}"#,
            ),
            "unknown_key",
        ),
        (
            th(
                "x",
                r#"{"subtask": "a", "action": "MOVE", "target": {"point": [1, 2]}}"#,
            ),
            "missing_key",
        ),
        (th("x", &mv(" . ", "[1, 2]")), "empty_label"),
        (th("x", &mv("d", "[1.0, 2]")), "bad_point"),
        (th("x", &mv("d", "[1]")), "bad_point"),
        (th("x", &mv("d", "[\"1\", 2]")), "bad_point"),
        (th("x", &mv("d", "\"1,2\"")), "wrong_type"),
        (th("x", &mv("d", "[1001, 0]")), "coordinate_out_of_range"),
        (th("x", &mv("d", "[-5, 0]")), "coordinate_out_of_range"),
        // beyond 64 bits a whole number parses as a float: still out of range, not "not an integer"
        (
            th("x", &mv("d", "[18446744073709551616, 0]")),
            "coordinate_out_of_range",
        ),
        (th("x", &mv("d", "[-1e20, 0]")), "coordinate_out_of_range"),
        (th("x", &mv("d", "[5.5e3, 0]")), "coordinate_out_of_range"),
        (th("x", &mv("d", "[2.5, 0]")), "bad_point"),
        (th("no tag", &mv("d", "[1, 2]")), "target_tag_count"),
        (
            th("<target>d|[1,2]</target><target>d|[1,2]</target>", &mv("d", "[1, 2]")),
            "target_tag_count",
        ),
        (th("<target>d|[1,2]</target>", STOP_JSON), "target_tag_count"),
        (
            th("<target>window|[1,2]</target>", &mv("door", "[1, 2]")),
            "target_label_mismatch",
        ),
        (
            th("<target>door|[1,3]</target>", &mv("door", "[1, 2]")),
            "target_point_mismatch",
        ),
        (th("<target> DOOR!|[1,2]</target>", &mv("door", "[1, 2]")), "ok"),
        (valid_move(), "ok"),
    ];
    for (text, want) in &cases {
        assert_eq!(code(text), *want, "for {text:?}: {:?}", parse_decision(text));
    }
}

#[test]
fn errors_point_at_the_offending_byte() {
    let text = format!("hello <think>x</think>{STOP_JSON}");
    assert_eq!(parse_decision(&text), Err(ProtocolError::LeadingText { pos: 0 }));
    let text = format!("<think>x</think>\n{STOP_JSON}  ok");
    let pos = text.find("ok").unwrap();
    assert_eq!(parse_decision(&text), Err(ProtocolError::TrailingText { pos }));
    let text = format!("<think>ab <obj>c|[1,2]</obj> <obj>d [3,4]</obj></think>{STOP_JSON}");
    let pos = text.rfind("<obj>").unwrap();
    assert_eq!(
        parse_decision(&text),
        Err(ProtocolError::MissingSeparator { tag: "obj", pos })
    );
    // Messages name the reason.
    let msg = parse_decision("<think>x</think>{\"subtask\": \"a\", \"action\": \"JUMP\"}")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("JUMP") && msg.contains("MOVE"), "{msg}");
}

#[test]
fn new_extracts_groundings_and_rejects_inconsistent_parts() {
    let target = Target {
        label: "door".into(),
        point: [500, 620],
    };
    let think = format!(
        "I see {} and go to {}.",
        Grounding {
            kind: GroundingKind::Obj,
            label: "sofa".into(),
            point: [1, 2]
        }
        .tag(),
        target.tag()
    );
    let d = Decision::new("go", Action::Move { target: target.clone() }, think).unwrap();
    assert_eq!(d.groundings.len(), 2);
    assert_eq!(d.groundings[1].kind, GroundingKind::Target);
    let err = Decision::new("go", Action::Move { target }, "no tag here").unwrap_err();
    assert_eq!(err, ProtocolError::TargetTagCount { found: 0, expected: 1 });
    assert_eq!(
        Decision::new("", Action::Stop, "x").unwrap_err(),
        ProtocolError::EmptySubtask
    );
}

// ---- generators for valid decisions ----

fn label_strategy() -> impl Strategy<Value = String> {
    "[a-zA-Zé][a-zA-Z0-9é _-]{0,10}[a-zA-Z0-9é]"
}

fn point_strategy() -> impl Strategy<Value = [u16; 2]> {
    (0u16..=1000, 0u16..=1000).prop_map(|(x, y)| [x, y])
}

fn kind_strategy() -> impl Strategy<Value = GroundingKind> {
    prop_oneof![Just(GroundingKind::Obj), Just(GroundingKind::PrevObj)]
}

fn action_strategy() -> impl Strategy<Value = Action> {
    let target = || (label_strategy(), point_strategy()).prop_map(|(label, point)| Target { label, point });
    let dir = prop_oneof![
        Just(TurnDirection::Left),
        Just(TurnDirection::Right),
        Just(TurnDirection::Around)
    ];
    prop_oneof![
        target().prop_map(|target| Action::Move { target }),
        (dir, proptest::option::of(target())).prop_map(|(direction, target)| Action::Turn { direction, target }),
        Just(Action::Stop),
    ]
}

/// A valid decision: text chunks (which may contain `<` as plain text) interleaved with groundings, and the
/// target tag (if any) at a random place.
fn decision_strategy() -> impl Strategy<Value = Decision> {
    let chunk = "[a-zA-Z0-9 .,;:!?'\"()=+|\\[\\]{}\n\u{4e00}-\u{4e10}-]{0,16}";
    let plain_lt = prop_oneof![
        Just(String::new()),
        Just(" a < b ".to_owned()),
        Just("<objx>".to_owned())
    ];
    let subtask = "\\PC{0,20}".prop_map(|s| format!("s{s}"));
    (
        subtask,
        action_strategy(),
        proptest::collection::vec(
            (chunk, plain_lt, kind_strategy(), label_strategy(), point_strategy()),
            0..5,
        ),
        any::<prop::sample::Index>(),
    )
        .prop_map(|(subtask, action, parts, at)| {
            let mut think = String::from("I ");
            let mut groundings = Vec::new();
            let target_at = at.index(parts.len() + 1);
            let push_target = |think: &mut String, groundings: &mut Vec<Grounding>| {
                if let Some(t) = action.target() {
                    think.push_str(&t.tag());
                    groundings.push(Grounding {
                        kind: GroundingKind::Target,
                        label: t.label.clone(),
                        point: t.point,
                    });
                }
            };
            for (i, (text, lt, kind, label, point)) in parts.into_iter().enumerate() {
                if i == target_at {
                    push_target(&mut think, &mut groundings);
                }
                think.push_str(&text);
                think.push_str(&lt);
                let g = Grounding { kind, label, point };
                think.push_str(&g.tag());
                groundings.push(g);
            }
            if target_at == groundings.iter().filter(|g| g.kind != GroundingKind::Target).count() {
                push_target(&mut think, &mut groundings);
            }
            Decision {
                subtask,
                action,
                think,
                groundings,
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn round_trip(d in decision_strategy()) {
        let text = d.to_text();
        prop_assert_eq!(parse_decision(&text), Ok(d.clone()));
        // Independent check of the JSON half with serde_json and the serde derive of Action.
        let json = &text[text.find("</think>").unwrap() + "</think>".len()..];
        let value: serde_json::Value = serde_json::from_str(json).unwrap();
        prop_assert_eq!(value["subtask"].as_str(), Some(d.subtask.as_str()));
        let action: Action = serde_json::from_value(value).unwrap();
        prop_assert_eq!(action, d.action.clone());
    }
}

// ---- mutation fuzz ----

const MUTATION_POOL: &[&str] = &[
    "<",
    ">",
    "/",
    "|",
    "[",
    "]",
    ",",
    "{",
    "}",
    "\"",
    ":",
    "0",
    "1000",
    "1001",
    "-",
    ".",
    " ",
    "\n",
    "\\",
    "<think>",
    "</think>",
    "<obj>",
    "</obj>",
    "<prev_obj>",
    "</prev_obj>",
    "<target>",
    "</target>",
    "\"action\"",
    "\"MOVE\"",
    "\"TURN\"",
    "\"STOP\"",
    "\"target\"",
    "null",
    "é",
    "\u{1F600}",
    "\u{0301}",
    "\u{FEFF}",
    "\u{0}",
    "ﬁ",
    "İ",
];

fn seed_texts() -> Vec<String> {
    vec![
        valid_move(),
        format!("<think>I have not moved yet. Nothing here.</think>\n{STOP_JSON}"),
        "<think>Turn. <obj>bed|[1,2]</obj> <target>hall|[900,450]</target></think>\n{\"subtask\": \"x\", \
         \"action\": \"TURN\", \"direction\": \"right\", \"target\": {\"label\": \"hall\", \"point\": [900, 450]}}"
            .to_owned(),
    ]
}

fn mutate(rng: &mut Pcg64Mcg, text: &str) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    for _ in 0..rng.random_range(1..=3) {
        let n = chars.len();
        let at = rng.random_range(0..=n);
        match rng.random_range(0..7) {
            0 if n > 0 => {
                // delete a short range
                let end = (at + rng.random_range(1..=4)).min(n);
                chars.drain(at.min(n)..end);
            }
            1 => {
                let piece = MUTATION_POOL[rng.random_range(0..MUTATION_POOL.len())];
                chars.splice(at..at, piece.chars());
            }
            2 if n > 0 => {
                // duplicate a range
                let start = at.min(n - 1);
                let end = (start + rng.random_range(1..=12)).min(n);
                let copy: Vec<char> = chars[start..end].to_vec();
                chars.splice(end..end, copy);
            }
            3 => chars.truncate(at),
            4 => {
                // random unicode scalar
                let c = loop {
                    if let Some(c) = char::from_u32(rng.random_range(0..0x11_0000)) {
                        break c;
                    }
                };
                chars.insert(at, c);
            }
            5 => {
                // swap two tags
                let s: String = chars.iter().collect();
                let tags = [
                    "<obj>",
                    "</obj>",
                    "<target>",
                    "</target>",
                    "<think>",
                    "</think>",
                    "<prev_obj>",
                ];
                let a = tags[rng.random_range(0..tags.len())];
                let b = tags[rng.random_range(0..tags.len())];
                chars = s.replacen(a, b, 1).chars().collect();
            }
            _ if n > 0 => {
                // replace a char by a digit or a byte-significant one
                let i = at.min(n - 1);
                chars[i] = ['9', '<', '"', '|', ']', 'x'][rng.random_range(0..6)];
            }
            _ => {}
        }
    }
    chars.into_iter().collect()
}

#[test]
fn never_panics_on_100k_mutated_outputs() {
    let seeds = seed_texts();
    for s in &seeds {
        assert!(parse_decision(s).is_ok(), "seed must be valid: {s}");
    }
    let mut rng = Pcg64Mcg::seed_from_u64(0x5EED_0005);
    let (mut ok, mut err) = (0usize, 0usize);
    for i in 0..100_000 {
        let base = &seeds[i % seeds.len()];
        let text = mutate(&mut rng, base);
        match parse_decision(&text) {
            Ok(d) => {
                ok += 1;
                // Whatever parses re-serializes to a text that parses to the same decision.
                assert_eq!(parse_decision(&d.to_text()).as_ref(), Ok(&d), "for {text:?}");
            }
            Err(e) => {
                err += 1;
                if let Some(pos) = e.pos() {
                    assert!(pos <= text.len() && text.is_char_boundary(pos), "{e:?} for {text:?}");
                }
                assert!(!e.to_string().is_empty());
            }
        }
    }
    // Both outcomes occur, so the mutations neither always break nor never break the text.
    assert!(ok > 1000 && err > 10_000, "ok {ok}, err {err}");
}
