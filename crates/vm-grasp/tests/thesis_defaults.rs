//! The profile defaults against the thesis, independently of the code: every value below is
//! typed in from the thesis (cited in `docs/README.md`: Appendix C, Tables C.1–C.3, and the
//! text) or from the spec's parameter tables (`docs/spec/grasp-controllers.md` §5–§6, the
//! thesis code's values), each with its table and row. Both the files in `configs/` and the
//! code's `Params::default()` must hold them. Where the profile departs from the thesis on
//! purpose (spec §12, D1–D25), the departure is named here with both values; options of this
//! project that the thesis has no value for are listed by name with the value that reproduces
//! the thesis. A key in a profile that is in none of these lists fails the test: add it to the
//! list it belongs to, with its source.
//!
//! (`profiles.rs` checks that the files equal the code's defaults; this file checks both
//! against the thesis.)

use toml::Value;
use vm_grasp::controllers::{
    feedback_medium_wrap, oc_lateral_pinch, oc_medium_wrap, oc_power_sphere, tp_lateral_pinch, tp_medium_wrap, tp_power_sphere, HandParams,
};

/// Where a value is written.
#[derive(Clone, Copy, Debug)]
enum Src {
    /// Thesis Appendix C: (table, row symbol).
    TableC(&'static str, &'static str),
    /// The thesis text: (section, what it says).
    Text(&'static str, &'static str),
    /// The spec's tables (the thesis code): (section, row).
    Spec(&'static str, &'static str),
}

/// What a profile key must hold.
#[derive(Debug)]
enum Expect {
    /// The source's value.
    Same(Value, Src),
    /// The thesis text's value where its code differs (spec §12): the profile follows the text.
    TextOverCode {
        value: Value,
        src: Src,
        code: Value,
        id: &'static str,
    },
    /// A documented departure: the profile holds `ours`, the thesis `thesis`.
    Departure {
        ours: Value,
        thesis: Value,
        src: Src,
        id: &'static str,
        why: &'static str,
    },
    /// An option of this project with no value in the thesis or its code; `off` reproduces the
    /// thesis and is the default.
    ProjectOption { off: Value, why: &'static str },
}

use Expect::*;
use Src::*;

impl std::fmt::Display for Src {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TableC(table, row) => write!(f, "thesis Table {table}, row {row}"),
            Text(section, what) => write!(f, "thesis {section}: {what}"),
            Spec(section, row) => write!(f, "spec {section}: {row}"),
        }
    }
}

fn f(x: f64) -> Value {
    Value::Float(x)
}

fn s(x: &str) -> Value {
    Value::String(x.into())
}

fn v3(x: [f64; 3]) -> Value {
    Value::Array(x.iter().map(|&c| f(c)).collect())
}

/// Numbers compare to 1e-12 relative (a TOML integer equals its float), the rest exactly.
fn same(a: &Value, b: &Value) -> bool {
    let num = |v: &Value| match v {
        Value::Float(x) => Some(*x),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    match (a, b) {
        (Value::Array(x), Value::Array(y)) => x.len() == y.len() && x.iter().zip(y).all(|(p, q)| same(p, q)),
        _ => match (num(a), num(b)) {
            (Some(x), Some(y)) => (x - y).abs() <= 1e-12 * x.abs().max(y.abs()),
            _ => a == b,
        },
    }
}

// ---------------------------------------------------------------------------------------------
// Settings shared by every profile
// ---------------------------------------------------------------------------------------------

fn common(object_centric: bool) -> Vec<(&'static str, Expect)> {
    let mut rows = vec![
        (
            "hand.joint_damping",
            Same(f(1e-4), Spec("§5.1/§6.0 mechanisms", "virtual-hand joint dampers 1e-4")),
        ),
        (
            "timing.tick_s",
            Same(f(0.008), Spec("§0 item 2 / §8", "one joint-state message at ~125 Hz")),
        ),
        (
            "timing.substeps",
            Same(Value::Integer(10), Spec("§0 item 2 / D13", "10 sub-steps per joint-state message")),
        ),
        (
            "timing.integrator",
            Same(s("explicit-euler"), Spec("§0 item 2 / §2.4", "explicit forward Euler")),
        ),
    ];
    if object_centric {
        rows.push((
            "parameters.joint_limit_stiffness",
            Same(f(0.01), Spec("§6.0 item 2", "deadzone joint limits k = 0.01")),
        ));
    }
    rows
}

// ---------------------------------------------------------------------------------------------
// Object-centric controllers: Appendix C
// ---------------------------------------------------------------------------------------------

/// Table C.1 (object-centric medium wrap) and spec §6.1.
fn oc_medium_wrap_rows() -> Vec<(&'static str, Expect)> {
    const T: &str = "C.1";
    let mut rows = common(true);
    rows.extend([
        ("parameters.object_stiffness", Same(f(5.0), TableC(T, "k_vo"))),
        ("parameters.object_damping", Same(f(5.0), TableC(T, "c_vo"))),
        ("parameters.contact_mass", Same(f(0.01), TableC(T, "m̄"))),
        ("parameters.base_stiffness", Same(f(0.05), TableC(T, "k_b"))),
        ("parameters.phalanx_ratio", Same(f(0.5), TableC(T, "p"))),
        ("parameters.finger_ratio", Same(f(1.5), TableC(T, "f"))),
        ("parameters.base_damping", Same(f(0.05), TableC(T, "c_b"))),
        ("parameters.max_exponential_damping", Same(f(0.1), TableC(T, "c_max"))),
        ("parameters.exponential_decay", Same(f(161.0), TableC(T, "α"))),
        ("parameters.thumb_damping", Same(f(10.0), TableC(T, "c_th"))),
        (
            "parameters.damper_gate_factor",
            TextOverCode {
                value: f(1.1),
                src: Text("§5.2.1", "damper threshold higher than the spring's, typically by a factor of 1.1"),
                code: f(1.05),
                id: "D5",
            },
        ),
        (
            "parameters.slider_damping",
            Same(f(0.1), Spec("§6.1 contact points item 6 (D9)", "prism_joint LinearDamper 0.1")),
        ),
        (
            "parameters.comeback_stiffness",
            Same(f(0.1), Spec("§6.1 contact points item 7 (D9)", "comeback spring 0.1")),
        ),
        (
            "parameters.wrist_stiffness",
            Same(f(0.01), Spec("§6.1 joint springs (D9)", "wr j1 / wr j2 angular spring 0.01")),
        ),
        (
            "parameters.knuckle_stiffness",
            Same(
                f(0.0),
                Spec("§6.1 joint springs", "the four J4 springs are commented out in the .jl"),
            ),
        ),
        (
            "parameters.placement_margin",
            Same(f(0.01), Spec("§6.1 placement, tangent branch (D9)", "+1 cm radius margin")),
        ),
        (
            "parameters.small_radius",
            Same(f(0.015), Spec("§6.1 placement (D10)", "r < 0.015: wrap-only branch")),
        ),
        (
            "parameters.small_offset",
            Same(f(0.007), Spec("§6.1 placement (D9)", "z_ffknuckle − r − 0.007")),
        ),
        (
            "parameters.small_placement_y",
            Same(f(-0.03), Spec("§6.1 placement", "wrap-only centre y = −0.03")),
        ),
        (
            "parameters.contact_start",
            Same(
                s("top"),
                Spec(
                    "§6.1 contact points item 4",
                    "at q = 0 the contact point sits at the top of the cylinder",
                ),
            ),
        ),
        (
            "parameters.wrap_only_thumb",
            Same(
                s("attracted"),
                Spec("§6.1 contact points", "the 14 attracted frames, thumb included, for every radius"),
            ),
        ),
        (
            "parameters.contact_damping",
            ProjectOption {
                off: f(0.0),
                why: "the thesis' revolute contact joints have no damper (§6.1 item 6)",
            },
        ),
        (
            "parameters.thumb_posture_stiffness",
            ProjectOption {
                off: f(0.0),
                why: "no thumb posture springs in the thesis",
            },
        ),
        (
            "parameters.distal_coupling_stiffness",
            ProjectOption {
                off: f(0.0),
                why: "J2 ≥ J1 coupling not modelled in the thesis (D21)",
            },
        ),
    ]);
    rows.extend(grip_rows(0.004));
    rows
}

/// The grip ("firmness", thesis §7.2 perspective) of the three object-centric profiles: a
/// departure from Appendix C (no squeeze there) with a squeeze depth chosen per grasp by
/// measurement in the MuJoCo testbed (REPORT.md, issue 13); 0 = Appendix C bit for bit.
fn grip_rows(squeeze_depth: f64) -> Vec<(&'static str, Expect)> {
    vec![
        (
            "parameters.grip.squeeze_depth",
            Departure {
                ours: f(squeeze_depth),
                thesis: f(0.0),
                src: Text("§5.2 object model", "the controller's object model is the told object"),
                id: "issue 13",
                why: "grip force: the fingers press with the servo's stiffness × the overlap (virtual-object grasping)",
            },
        ),
        (
            "parameters.grip.start_s",
            ProjectOption {
                off: f(10.0),
                why: "the squeeze starts after the thesis' 10 s convergence time",
            },
        ),
        (
            "parameters.grip.ramp_s",
            ProjectOption {
                off: f(2.0),
                why: "a smoothstep ramp, no step in the commands",
            },
        ),
    ]
}

/// Table C.2 (object-centric power sphere) and spec §6.2.
fn oc_power_sphere_rows() -> Vec<(&'static str, Expect)> {
    const T: &str = "C.2";
    let mut rows = common(true);
    rows.extend([
        ("parameters.object_stiffness", Same(f(5.0), TableC(T, "k_vo"))),
        ("parameters.object_damping", Same(f(5.0), TableC(T, "c_vo"))),
        ("parameters.contact_mass", Same(f(0.01), TableC(T, "m"))),
        ("parameters.base_stiffness", Same(f(0.05), TableC(T, "k_b"))),
        ("parameters.phalanx_ratio", Same(f(0.1), TableC(T, "p"))),
        (
            "parameters.finger_ratio",
            TextOverCode {
                value: f(1.0),
                src: TableC(T, "f"),
                code: f(1.5),
                id: "D1",
            },
        ),
        ("parameters.spacing_stiffness", Same(f(0.001), TableC(T, "k_sp"))),
        (
            "parameters.base_damping",
            TextOverCode {
                value: f(0.05),
                src: TableC(T, "c_b"),
                code: f(0.15),
                id: "D2",
            },
        ),
        ("parameters.max_exponential_damping", Same(f(0.2), TableC(T, "c_max"))),
        ("parameters.exponential_decay", Same(f(161.0), TableC(T, "α"))),
        (
            "parameters.thumb_damping",
            TextOverCode {
                value: f(10.0),
                src: TableC(T, "c_th"),
                code: f(5.0),
                id: "D3",
            },
        ),
        (
            "parameters.damper_gate_factor",
            Same(
                f(1.1),
                Text("§5.2.1", "damper threshold higher than the spring's, typically by a factor of 1.1"),
            ),
        ),
        (
            "parameters.contact_inertia_factor",
            Same(f(0.001), Spec("§6.2 contact points (D22)", "inertia I₃·(0.001·R²/5)")),
        ),
        (
            "parameters.spacing_damping",
            Same(f(0.001), Spec("§6.2 finger spacing", "LinearDamper 0.001")),
        ),
        (
            "parameters.spacing_angle",
            Same(f(0.6), Spec("§6.2 finger spacing (D25)", "angular spring length L = 0.6")),
        ),
        (
            "parameters.thumb_opposition",
            Same(f(1.22), Spec("§6.2 finger spacing", "th spring length 1.22")),
        ),
        (
            "parameters.thumb_opposition_stiffness",
            Same(f(0.001), Spec("§6.2 finger spacing", "th j4 error LinearSpring 0.001")),
        ),
        (
            "parameters.wrist_stiffness",
            Same(
                f(0.0),
                Spec("§6.2 massive thumb damper", "the WRJ1 spring is commented out in the .jl"),
            ),
        ),
        (
            "parameters.small_radius",
            Same(f(0.02), Spec("§6.2 ball placement (D11)", "R < 0.02: fingertip pinch")),
        ),
        (
            "parameters.placement_height",
            Same(f(0.33), Spec("§6.2 ball placement (D4)", "centre z = 0.33")),
        ),
        (
            "parameters.large_placement_height",
            Departure {
                ours: f(0.35),
                thesis: f(0.33),
                src: Spec("§6.2 ball placement (D4)", "centre z = 0.33 for every ball"),
                id: "issue 13",
                why: "balls the thumb hangs back from (R ≥ thumb_fade_radius) sit 2 cm further along the fingers, whose distal phalanges then close under the hanging ball instead of a little-finger–thumb pinch",
            },
        ),
        (
            "parameters.placement_gap",
            Departure {
                ours: f(0.01),
                thesis: f(0.021),
                src: Spec(
                    "§6.2 ball placement (D4)",
                    "the .jl: centre y = −R − 0.021; the notebook −R − 0.01; the text: tangent to the palm",
                ),
                id: "issue 13",
                why: "the notebook's gap, nearer the text's tangent ball: with the code's the randomised testbed balls are squeezed out at release",
            },
        ),
        (
            "parameters.small_placement_y",
            Same(f(-0.11), Spec("§6.2 ball placement (D4)", "R < 0.02: centre y = −0.11")),
        ),
        (
            "parameters.contact_start",
            Same(
                s("top"),
                Spec("§6.2 contact points", "at q = 0 every contact point is at the north pole"),
            ),
        ),
        (
            "parameters.contact_damping",
            ProjectOption {
                off: f(0.0),
                why: "no damping on the thesis' contact joints (§6.2: commented out)",
            },
        ),
        (
            "parameters.thumb_posture_stiffness",
            ProjectOption {
                off: f(0.0),
                why: "no thumb posture springs in the thesis",
            },
        ),
        (
            "parameters.distal_coupling_stiffness",
            ProjectOption {
                off: f(0.0),
                why: "J2 ≥ J1 coupling not modelled in the thesis (D21)",
            },
        ),
        (
            "parameters.thumb_fade_radius",
            Departure {
                ours: f(0.0325),
                thesis: f(0.0),
                src: Spec(
                    "§6.2 massive thumb damper",
                    "LinearDamper 3×3 on ee thmiddle diff, constant, every ball size",
                ),
                id: "issue 13",
                why: "with the constant damper the thumb never closes on balls of Ø 6 cm or less (it starts 3–5 cm off); \
                      below R = 3.25 cm it fades with distance (α = exponential_decay); 0 is the thesis bit for bit",
            },
        ),
        (
            "parameters.thumb_fade_wrist_stiffness",
            Departure {
                ours: f(0.01),
                thesis: f(0.0),
                src: Spec(
                    "§6.2 massive thumb damper (B15)",
                    "the WRJ1 spring is commented out in the .jl; the notebook has 0.01",
                ),
                id: "issue 13",
                why: "only where the thumb damper fades (thumb_fade_radius): the free thumb rolls the hand about the ball on WRJ1",
            },
        ),
    ]);
    rows.extend(grip_rows(0.002));
    rows
}

/// Table C.3 (object-centric lateral pinch) and spec §6.3.
fn oc_lateral_pinch_rows() -> Vec<(&'static str, Expect)> {
    const T: &str = "C.3";
    let mut rows = common(true);
    rows.extend([
        ("parameters.object_stiffness", Same(f(5.0), TableC(T, "k_vo"))),
        ("parameters.object_damping", Same(f(5.0), TableC(T, "c_vo"))),
        ("parameters.contact_mass", Same(f(0.01), TableC(T, "m"))),
        ("parameters.index_normal_stiffness", Same(f(0.01), TableC(T, "k_x"))),
        ("parameters.tangential_stiffness", Same(f(0.1), TableC(T, "k_yz"))),
        ("parameters.corner_stiffness", Same(f(0.1), TableC(T, "k_pull"))),
        ("parameters.base_damping", Same(f(0.05), TableC(T, "c_b"))),
        ("parameters.max_exponential_damping", Same(f(0.1), TableC(T, "c_max"))),
        ("parameters.exponential_decay", Same(f(460.0), TableC(T, "α"))),
        (
            "parameters.damper_gate_factor",
            Same(
                f(1.1),
                Text("§5.2.1", "damper threshold higher than the spring's, typically by a factor of 1.1"),
            ),
        ),
        (
            "parameters.thumb_damping",
            TextOverCode {
                value: f(0.0),
                src: Text("§5.2.4", "thumb damping turned out to be ineffective; none in Table C.3"),
                code: f(1.0),
                id: "D7",
            },
        ),
        (
            "parameters.thumb_normal_stiffness",
            Same(f(0.1), Spec("§6.3 contact springs (D8)", "kx = 0.1 for thtip and thdistal")),
        ),
        (
            "parameters.corner_damping",
            Same(f(0.05), Spec("§6.3 corner pulling (D8)", "D 3×3 0.05")),
        ),
        (
            "parameters.slider_damping",
            Same(
                f(0.05),
                Spec("§6.3 sub-mechanism item 6 (D8)", "LinearDamper 0.05 on each prismatic joint"),
            ),
        ),
        (
            "parameters.slider_limit_stiffness",
            Same(f(5.0), Spec("§6.3 sub-mechanism item 7 (D8)", "deadzone springs k = 5.0")),
        ),
        (
            "parameters.slider_margin",
            Same(
                f(0.015),
                Spec("§6.3 sub-mechanism item 7 (D8)", "bounds ±(w − 0.015), ±(0.05 − 0.015)"),
            ),
        ),
        (
            "parameters.thumb_centring_stiffness",
            Same(f(0.1), Spec("§6.3 thumb push / centring (D8)", "LinearSpring 0.1")),
        ),
        (
            "parameters.thumb_centring_damping",
            Same(f(0.05), Spec("§6.3 thumb push / centring (D8)", "LinearDamper 0.05")),
        ),
        (
            "parameters.index_face_x",
            Same(f(0.042), Spec("§6.3 box placement", "the −x face is always at x = 0.042")),
        ),
        (
            "parameters.placement_y",
            Same(f(-0.03), Spec("§6.3 box placement", "centre y = −0.03")),
        ),
        (
            "parameters.bottom_z",
            Same(f(0.32), Spec("§6.3 box placement", "the bottom face is at z = 0.32")),
        ),
        (
            "parameters.palm_barrier_stiffness",
            Departure {
                ours: f(5.0),
                thesis: f(0.0),
                src: Spec(
                    "§6.3 collision points",
                    "only finger points are repulsed by the box (none on the palm)",
                ),
                id: "issue 13",
                why: "with this URDF the wrist turns the palm box into the told box and the book is pressed onto the palm; \
                      a barrier (k_vo) on the palm box keeps it out (test lateral_pinch_palm.rs)",
            },
        ),
        (
            "parameters.palm_clearance",
            ProjectOption {
                off: f(0.002),
                why: "inactive while palm_barrier_stiffness = 0 (the thesis)",
            },
        ),
    ]);
    rows.extend(grip_rows(0.002));
    rows
}

/// Appendix C's "associated 20 %-distance" d: the decay α leaves 20 % of the damping at d,
/// α = −ln(0.2)/d. Tables C.1 and C.2 (d = 1 cm, α = 161) agree to 0.05 %; Table C.3 does not
/// (d = 5 mm with α = 460 leaves 10 %, spec D6); the profile keeps the table's α.
#[test]
fn appendix_c_decay_rates_match_their_20_percent_distances_except_d6() {
    for (table, alpha, d) in [("C.1", 161.0, 0.01), ("C.2", 161.0, 0.01)] {
        let from_d = -(0.2f64.ln()) / d;
        assert!(
            (alpha - from_d).abs() / from_d < 5e-4,
            "Table {table}: α = {alpha} but −ln(0.2)/{d} = {from_d:.2}"
        );
    }
    // D6: the named exception, with its numbers.
    let (alpha, d) = (460.0f64, 0.005);
    let left = (-alpha * d).exp();
    assert!(
        (left - 0.1).abs() < 0.001,
        "Table C.3: exp(−460·0.005) = {left:.4}, spec D6 says 10 %"
    );
    assert!((-(0.2f64.ln()) / d - 321.9).abs() < 0.05, "spec D6: the text's formula gives 321.9");
}

// ---------------------------------------------------------------------------------------------
// Hand-centric and feedback controllers: the spec's tables (the thesis gives no table of them)
// ---------------------------------------------------------------------------------------------

fn tp_medium_wrap_schedule(prefix: &str, t_start: f64, t_end: f64, feedback: bool) -> Vec<(String, Expect)> {
    let sched = if feedback {
        Spec("§6.4 item 6 (D19)", "t_start = 2 s, t_end = 10 s")
    } else {
        Spec("§5.1 schedule", "t_start = 30 s, t_end = 40 s")
    };
    let row = |k: &str, e: Expect| (format!("{prefix}schedule.{k}"), e);
    vec![
        row("t_start", Same(f(t_start), sched)),
        row("t_end", Same(f(t_end), sched)),
        row("rail_travel", Same(f(0.25), Spec("§5.1 schedule", "rail target 0.25·c"))),
        row(
            "thumb_rest_length",
            Same(f(0.12), Spec("§5.1 schedule", "th spring length 0.12·(1 − c/0.6)")),
        ),
        row("thumb_rest_end", Same(f(0.6), Spec("§5.1 schedule", "th spring length, c ≤ 0.6"))),
        row("thj4_open", Same(f(1.22), Spec("§5.1 schedule", "THJ4 target 1.22 − 0.42·(c/0.4)"))),
        row("thj4_closed", Same(f(0.8), Spec("§5.1 schedule", "THJ4 target 1.22 → 0.80"))),
        row("thj4_end", Same(f(0.4), Spec("§5.1 schedule", "THJ4 target, c ≤ 0.4"))),
        row(
            "thj4_stiffness",
            Same(f(0.01), Spec("§5.1 schedule", "THJ4 spring 0.01·(1 − c/0.5)")),
        ),
        row("thj4_release_end", Same(f(0.5), Spec("§5.1 schedule", "THJ4 spring, c ≤ 0.5"))),
    ]
}

fn tp_medium_wrap_params(prefix: &str, cart_stiffness: Expect) -> Vec<(String, Expect)> {
    let knots = Value::Array(
        [
            [0.011, -0.010, 0.442],
            [0.011, -0.075, 0.410],
            [0.011, -0.065, 0.320],
            [0.011, -0.0275, 0.280],
            [0.011, -0.010, 0.340],
        ]
        .into_iter()
        .map(v3)
        .collect(),
    );
    let row = |k: &str, e: Expect| (format!("{prefix}{k}"), e);
    vec![
        row("rail_knots", Same(knots, Spec("§5.1 rail", "knots 1–5"))),
        row("cart_inertance", Same(f(1.0), Spec("§5.1 cart components", "CartInertance 1.0 kg"))),
        row("cart_stiffness", cart_stiffness),
        row("cart_damping", Same(f(1.0), Spec("§5.1 cart components", "CartDamper 1.0"))),
        row("fingertip_stiffness", Same(f(1.0), Spec("§5.1 VMS", "xx position spring 3×3 1.0"))),
        row("fingertip_damping", Same(f(0.1), Spec("§5.1 VMS", "xx position damper 3×3 0.1"))),
        row(
            "thumb_stiffness",
            Same(f(0.1), Spec("§5.1 VMS", "th position error LinearSpring 0.1")),
        ),
        row(
            "thumb_damping",
            Same(f(0.1), Spec("§5.1 VMS", "th position error LinearDamper 0.1")),
        ),
        row(
            "thumb_abduction_damping",
            Same(f(0.001), Spec("§5.1 VMS", "th j4 angle error LinearDamper 0.001")),
        ),
        row(
            "joint_stiffness",
            Same(f(0.01), Spec("§5.1 VMS", "LFJ5, FF/MF/RF/LF J4, WRJ1 LinearSpring 0.01")),
        ),
        row(
            "thumb_repulsion_force",
            Departure {
                ours: f(0.0),
                thesis: f(-10.0),
                src: Text(
                    "§4.2.1",
                    "a Gaussian spring between the thumb and the index distal phalanx (−10 N in the notebook)",
                ),
                id: "D12",
                why: "absent in the thesis' ROS code (.jl); a named parameter turns it on",
            },
        ),
        row(
            "thumb_repulsion_width",
            Same(f(0.01), Spec("§12 D12", "the notebook's Gaussian width 1 cm")),
        ),
    ]
}

fn tp_medium_wrap_rows() -> Vec<(String, Expect)> {
    let mut rows = owned(common(false));
    rows.extend(tp_medium_wrap_params(
        "parameters.",
        Same(f(10.0), Spec("§5.1 cart components", "cart positioning spring 10.0")),
    ));
    rows.extend(tp_medium_wrap_schedule("parameters.", 30.0, 40.0, false));
    rows
}

fn feedback_rows() -> Vec<(String, Expect)> {
    let mut rows = owned(common(false));
    rows.extend(owned(vec![
        (
            "parameters.feedback_stiffness",
            Same(f(0.0005), Spec("§6.4 item 5 (D18)", "feedback_stiffness = 0.0005")),
        ),
        (
            "parameters.feedback_band",
            Same(f(0.05), Spec("§6.4 item 5", "deadzone springs (−0.05, 0.05)")),
        ),
        (
            "parameters.feedback_excluded",
            Same(
                Value::Array(vec![s("rh_RFJ0")]),
                Spec("§6.4 item 5", "RFJ0 excluded: hardware failure"),
            ),
        ),
    ]));
    rows.extend(tp_medium_wrap_params(
        "parameters.wrap.",
        Same(f(1.0), Spec("§6.4 item 3 (D19)", "cart spring stiffness 1.0")),
    ));
    rows.extend(tp_medium_wrap_schedule("parameters.wrap.", 2.0, 10.0, true));
    rows
}

fn tp_power_sphere_rows() -> Vec<(String, Expect)> {
    let t = |what: &'static str| Spec("§5.2 schedule", what);
    let mut rows = common(false);
    rows.extend([
        ("parameters.stiffness", Same(f(0.01), Spec("§5.2 mechanisms", "K = 0.01"))),
        ("parameters.damping", Same(f(0.001), Spec("§5.2 mechanisms", "D = 0.001"))),
        (
            "parameters.lfj5_stiffness",
            Same(f(0.001), Spec("§5.2 VMS", "lf j5 angular spring 0.001")),
        ),
        (
            "parameters.wrist_stiffness",
            Same(f(0.01), Spec("§5.2 VMS", "wr j1 angular spring 0.01")),
        ),
        (
            "parameters.wrist_damping",
            Same(f(0.01), Spec("§5.2 VMS", "wr j1 angular damper 0.01")),
        ),
        ("parameters.t_start", Same(f(20.0), t("t_start = 20 s"))),
        ("parameters.t_end", Same(f(30.0), t("t_end = 30 s"))),
        ("parameters.spacing_angle", Same(f(0.5), t("finger spacing 0.5·(c/0.3)"))),
        ("parameters.spread_end", Same(f(0.3), t("finger spacing, c < 0.3"))),
        ("parameters.thumb_opposition", Same(f(1.22), t("THJ4 target 1.22·(c/0.3)"))),
        ("parameters.mcp_angle", Same(f(1.57), t("J3 target 1.57·(c − 0.3)/0.5"))),
        ("parameters.mcp_start", Same(f(0.3), t("J3, 0.3 ≤ c ≤ 0.8"))),
        ("parameters.mcp_end", Same(f(0.8), t("J3, 0.3 ≤ c ≤ 0.8"))),
        ("parameters.pip_angle", Same(f(1.57), t("J2 target 1.57·(c − 0.5)/0.4"))),
        ("parameters.pip_start", Same(f(0.5), t("J2, 0.5 ≤ c ≤ 0.9"))),
        ("parameters.pip_end", Same(f(0.9), t("J2, 0.5 ≤ c ≤ 0.9"))),
        ("parameters.dip_angle", Same(f(1.57), t("J1 target 1.57·(c − 0.7)/0.3"))),
        ("parameters.dip_start", Same(f(0.7), t("J1, 0.7 ≤ c ≤ 1.0"))),
        ("parameters.thj5_angle", Same(f(1.05), t("th J5 target 1.05·(c − 0.6)/…"))),
        ("parameters.thj2_angle", Same(f(0.7), t("th J2 target 0.7·(c − 0.5)/0.4"))),
        ("parameters.thj1_angle", Same(f(1.57), t("th J1 target 1.57·(c − 0.7)/0.3"))),
        (
            "parameters.thj5_ramp",
            TextOverCode {
                value: s("intended"),
                src: Text("§4.2.2 Fig. 4.8", "sequential MCP → PIP → DIP, THJ5 over c ∈ [0.6, 0.9]"),
                code: s("thesis-code"),
                id: "D16",
            },
        ),
    ]);
    owned(rows)
}

fn tp_lateral_pinch_rows() -> Vec<(String, Expect)> {
    let t = |what: &'static str| Spec("§5.3 schedule", what);
    let v = |what: &'static str| Spec("§5.3 VMS", what);
    let mut rows = common(false);
    rows.extend([
        ("parameters.t_start", Same(f(10.0), t("t_start = 10 s"))),
        ("parameters.t_end", Same(f(20.0), t("t_end = 20 s"))),
        (
            "parameters.thumb_target_offset",
            Same(
                v3([0.012, 0.0, 0.0]),
                v("th target position FramePoint(rh_ffmiddle, (0.012, 0, 0))"),
            ),
        ),
        (
            "parameters.thumb_stiffness",
            Same(f(0.5), t("phase 1: th position spring 0.5·(c/0.6)")),
        ),
        ("parameters.phase1_end", Same(f(0.6), t("phase 1, c < 0.6"))),
        ("parameters.thumb_damping", Same(f(0.1), v("th position error LinearDamper 0.1"))),
        ("parameters.inward_start", Same(f(0.8), t("phase 2, c > 0.8"))),
        (
            "parameters.target_motion",
            TextOverCode {
                value: s("gradual"),
                src: Text("§4.2.3", "the target point is gradually moved inward"),
                code: s("jump"),
                id: "D14",
            },
        ),
        ("parameters.thj1_target", Same(f(1.5), v("th j1 target angle 1.5"))),
        (
            "parameters.thj1_stiffness",
            Same(f(0.01), t("th j1 angular spring 0.01·(c − 0.8)/0.2")),
        ),
        ("parameters.ffj2_target", Same(f(1.57), v("ff j2 angle target 1.57 (D15)"))),
        ("parameters.ffj2_stiffness", Same(f(0.01), t("ff j2 spring 0.01·(c − 0.3)/0.7"))),
        ("parameters.ffj2_start", Same(f(0.3), t("ff j2 spring, c > 0.3"))),
        ("parameters.lfj5_stiffness", Same(f(0.001), v("lf j5 angular spring 0.001"))),
        ("parameters.ffj4_stiffness", Same(f(0.01), v("ff j4 angular spring 0.01"))),
        ("parameters.j4_stiffness", Same(f(0.001), v("mf/rf/lf j4 angular spring 0.001"))),
        (
            "parameters.joint_limit_stiffness",
            Same(f(0.01), Spec("§5.3 mechanisms", "deadzone limit springs k = 0.01")),
        ),
    ]);
    owned(rows)
}

fn owned(rows: Vec<(&'static str, Expect)>) -> Vec<(String, Expect)> {
    rows.into_iter().map(|(k, e)| (k.to_string(), e)).collect()
}

/// The expectations for a profile file.
fn rows_for(file: &str) -> Vec<(String, Expect)> {
    match file {
        "object-centric_medium-wrap.toml" => owned(oc_medium_wrap_rows()),
        "object-centric_power-sphere.toml" => owned(oc_power_sphere_rows()),
        "object-centric_lateral-pinch.toml" => owned(oc_lateral_pinch_rows()),
        "hand-centric_medium-wrap.toml" => tp_medium_wrap_rows(),
        "hand-centric_power-sphere.toml" => tp_power_sphere_rows(),
        "hand-centric_lateral-pinch.toml" => tp_lateral_pinch_rows(),
        "feedback_medium-wrap.toml" => feedback_rows(),
        other => panic!("no thesis table for configs/{other}"),
    }
}

/// The code's defaults for a profile file: its `[parameters]` (`Params::default()`), and the
/// `[hand]` / `[timing]` defaults.
fn code_defaults(file: &str) -> toml::Table {
    let params = match file {
        "object-centric_medium-wrap.toml" => toml::Table::try_from(oc_medium_wrap::Params::default()),
        "object-centric_power-sphere.toml" => toml::Table::try_from(oc_power_sphere::Params::default()),
        "object-centric_lateral-pinch.toml" => toml::Table::try_from(oc_lateral_pinch::Params::default()),
        "hand-centric_medium-wrap.toml" => toml::Table::try_from(tp_medium_wrap::Params::default()),
        "hand-centric_power-sphere.toml" => toml::Table::try_from(tp_power_sphere::Params::default()),
        "hand-centric_lateral-pinch.toml" => toml::Table::try_from(tp_lateral_pinch::Params::default()),
        "feedback_medium-wrap.toml" => toml::Table::try_from(feedback_medium_wrap::Params::default()),
        other => panic!("no code defaults for configs/{other}"),
    }
    .unwrap();
    let mut t = toml::Table::new();
    t.insert("parameters".into(), Value::Table(params));
    t.insert("hand".into(), Value::Table(toml::Table::try_from(HandParams::default()).unwrap()));
    // The [timing] defaults of a profile that leaves the section out.
    let bare = vm_grasp::Profile::parse(&format!("[controller]\n{}", controller_lines(file)), file).unwrap();
    let mut timing = toml::Table::new();
    timing.insert("tick_s".into(), f(bare.tick_s));
    timing.insert("substeps".into(), Value::Integer(bare.substeps() as i64));
    let integrator = match bare.integrator() {
        vm_grasp::vm_core::Integrator::ExplicitEuler => "explicit-euler",
        vm_grasp::vm_core::Integrator::SemiImplicitEuler => "semi-implicit-euler",
        vm_grasp::vm_core::Integrator::Rk4 => "rk4",
    };
    timing.insert("integrator".into(), s(integrator));
    t.insert("timing".into(), Value::Table(timing));
    t
}

/// `strategy = …` and `grasp = …` of a profile file name.
fn controller_lines(file: &str) -> String {
    let stem = file.trim_end_matches(".toml");
    let (strategy, grasp) = stem.split_once('_').unwrap();
    let mut text = format!("strategy = \"{strategy}\"\ngrasp = \"{grasp}\"\n");
    if strategy == "object-centric" {
        let object = match grasp {
            "medium-wrap" => "shape = \"cylinder\"\nradius = 0.03\nhalf_length = 0.1\n",
            "power-sphere" => "shape = \"sphere\"\nradius = 0.04\n",
            _ => "shape = \"box\"\nhalf_extents = [0.015, 0.065, 0.05]\n",
        };
        text.push_str("[object]\n");
        text.push_str(object);
    }
    text
}

fn lookup<'a>(table: &'a toml::Table, dotted: &str) -> Option<&'a Value> {
    let mut parts = dotted.split('.');
    let mut v = table.get(parts.next()?)?;
    for p in parts {
        v = v.as_table()?.get(p)?;
    }
    Some(v)
}

/// Every dotted leaf key of the sections the thesis has values for.
fn leaf_keys(table: &toml::Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in table {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            Value::Table(t) => leaf_keys(t, &key, out),
            _ => out.push(key),
        }
    }
}

const PROFILES: [&str; 7] = [
    "object-centric_medium-wrap.toml",
    "object-centric_power-sphere.toml",
    "object-centric_lateral-pinch.toml",
    "hand-centric_medium-wrap.toml",
    "hand-centric_power-sphere.toml",
    "hand-centric_lateral-pinch.toml",
    "feedback_medium-wrap.toml",
];

/// Checks one source of defaults (a file or the code) against the expectations.
fn check(what: &str, table: &toml::Table, rows: &[(String, Expect)]) -> Vec<String> {
    let mut bad = Vec::new();
    for (key, e) in rows {
        let Some(got) = lookup(table, key) else {
            bad.push(format!("{what}: {key} missing"));
            continue;
        };
        match e {
            Same(want, src) => {
                if !same(got, want) {
                    bad.push(format!("{what}: {key} = {got}, the thesis' {want} ({src})"));
                }
            }
            TextOverCode { value, src, code, id } => {
                if !same(got, value) {
                    let note = if same(got, code) { " (the thesis code's value)" } else { "" };
                    bad.push(format!(
                        "{what}: {key} = {got}{note}, the thesis text's {value} ({src}; code {code}, spec {id})"
                    ));
                }
            }
            Departure {
                ours,
                thesis,
                src,
                id,
                why,
            } => {
                if !same(got, ours) {
                    bad.push(format!(
                        "{what}: {key} = {got}, the documented departure {id} is {ours} (thesis {thesis}, {src}: {why})"
                    ));
                }
            }
            ProjectOption { off, why } => {
                if !same(got, off) {
                    bad.push(format!("{what}: {key} = {got}, its thesis-reproducing default is {off} ({why})"));
                }
            }
        }
    }
    bad
}

/// Every value of every profile file equals the thesis' (or its named departure).
#[test]
fn profile_files_hold_the_thesis_values() {
    let mut bad = Vec::new();
    for file in PROFILES {
        let path = vm_grasp::project_path(&format!("configs/{file}"));
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let table: toml::Table = text.parse().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        bad.extend(check(&format!("configs/{file}"), &table, &rows_for(file)));
    }
    assert!(bad.is_empty(), "profile files differ from the thesis:\n{}", bad.join("\n"));
}

/// Every code default equals the thesis' (or its named departure).
#[test]
fn code_defaults_hold_the_thesis_values() {
    let mut bad = Vec::new();
    for file in PROFILES {
        bad.extend(check(&format!("defaults of {file}"), &code_defaults(file), &rows_for(file)));
    }
    assert!(bad.is_empty(), "code defaults differ from the thesis:\n{}", bad.join("\n"));
}

/// No key of a profile goes unchecked: each is a thesis value, a named departure or a listed
/// project option. A new key fails here until it is listed with its source.
#[test]
fn every_profile_key_is_listed_with_its_source() {
    let mut bad = Vec::new();
    for file in PROFILES {
        let rows = rows_for(file);
        let listed: Vec<&str> = rows.iter().map(|(k, _)| k.as_str()).collect();
        let path = vm_grasp::project_path(&format!("configs/{file}"));
        let table: toml::Table = std::fs::read_to_string(&path).unwrap().parse().unwrap();
        let mut keys = Vec::new();
        for section in ["hand", "timing", "parameters"] {
            if let Some(Value::Table(t)) = table.get(section) {
                leaf_keys(t, section, &mut keys);
            }
        }
        leaf_keys(
            &toml::Table::from_iter([("parameters".to_string(), code_defaults(file)["parameters"].clone())]),
            "",
            &mut keys,
        );
        keys.sort();
        keys.dedup();
        for k in keys {
            if !listed.contains(&k.as_str()) {
                bad.push(format!(
                    "configs/{file}: {k} has no entry in thesis_defaults.rs (a thesis value, a departure or a project option)"
                ));
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// Every row of Tables C.1–C.3 is checked by a key above (the d rows by the decay test).
#[test]
fn every_appendix_c_row_is_checked() {
    let tables: [(&str, &str, &[&str]); 3] = [
        (
            "C.1",
            "object-centric_medium-wrap.toml",
            &["k_vo", "c_vo", "m̄", "k_b", "p", "f", "c_b", "c_max", "α", "c_th"],
        ),
        (
            "C.2",
            "object-centric_power-sphere.toml",
            &["k_vo", "c_vo", "m", "k_b", "p", "f", "k_sp", "c_b", "c_max", "α", "c_th"],
        ),
        (
            "C.3",
            "object-centric_lateral-pinch.toml",
            &["k_vo", "c_vo", "m", "k_x", "k_yz", "k_pull", "c_b", "c_max", "α"],
        ),
    ];
    for (table, file, symbols) in tables {
        let rows = rows_for(file);
        let cited: Vec<&str> = rows
            .iter()
            .filter_map(|(_, e)| match e {
                Same(_, TableC(t, sym)) | TextOverCode { src: TableC(t, sym), .. } if *t == table => Some(*sym),
                _ => None,
            })
            .collect();
        let mut want: Vec<&str> = symbols.to_vec();
        let mut got = cited.clone();
        want.sort();
        got.sort();
        assert_eq!(got, want, "Table {table}: rows checked");
    }
}
