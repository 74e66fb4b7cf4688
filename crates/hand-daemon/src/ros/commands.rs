//! Run-time commands received over ROS 2, parsed and validated on the DDS thread.
//!
//! | topic (default) | type | content |
//! |---|---|---|
//! | `/hand_daemon/grasp` | `std_msgs/String` | `start` \| `release` \| `hold` |
//! | `/hand_daemon/profile` | `std_msgs/String` | path of a grasp profile (TOML) to switch to |
//! | `/hand_daemon/object` | `std_msgs/Float64MultiArray` | see [`parse_object_array`] |
//! | `/hand_daemon/object_spec` | `std_msgs/String` | `--object` syntax, see [`parse_object_spec`] |
//!
//! A command that does not parse or validate is rejected with a reason (logged, published on
//! the command-result topic, counted) and never reaches the control loop.
//!
//! Parsing here is cheap and bounded: a text longer than [`MAX_COMMAND_TEXT_BYTES`] is
//! rejected unread, and a profile path is only checked for form ([`parse_profile`]); the file
//! is read and validated on the daemon's command thread ([`load_profile`]), never on the
//! thread that moves joint states. A command's text is echoed (logs, command-result topic)
//! only as an [`excerpt`] of at most [`MAX_ECHO_CHARS`] characters.

use std::path::{Path, PathBuf};

use vm_grasp::profile::ObjectPlacement;
use vm_grasp::{ObjectSpec, Profile};

use super::msg::Float64MultiArray;

/// Largest accepted object size parameter (m): a radius, half length or half extent.
pub const MAX_OBJECT_SIZE_M: f64 = 0.5;
/// Largest accepted distance of the object centre from the hand's world origin (m).
pub const MAX_OBJECT_DISTANCE_M: f64 = 2.0;

/// Longest run-time command text accepted (bytes): a grasp word, a profile path (Linux's
/// `PATH_MAX` is 4096) or an object spec all fit.
pub const MAX_COMMAND_TEXT_BYTES: usize = 4096;
/// A command's text is echoed with at most this many characters, then "…".
pub const MAX_ECHO_CHARS: usize = 120;
/// A report line (logs, command-result topic) has at most this many characters, then "…".
pub const MAX_REPORT_CHARS: usize = 512;

/// At most `max_chars` characters of `text` (escaped as by `escape_debug`, so control
/// characters cannot forge log lines), followed by "…" when cut.
pub fn excerpt(text: &str, max_chars: usize) -> String {
    let mut out = String::with_capacity(max_chars.min(text.len()) + 4);
    for (n, c) in text.chars().flat_map(char::escape_debug).enumerate() {
        if n == max_chars {
            out.push('…');
            return out;
        }
        out.push(c);
    }
    out
}

/// `line` cut to [`MAX_REPORT_CHARS`] characters (with "…"), for logs and topics.
pub fn bounded_report(line: String) -> String {
    match line.char_indices().nth(MAX_REPORT_CHARS) {
        Some((cut, _)) => {
            let mut line = line;
            line.truncate(cut);
            line.push('…');
            line
        }
        None => line,
    }
}

/// Why a run-time command was rejected while parsing. `Display` is the reason published on the
/// command-result topic (after `rejected <topic> '<text>': `), part of the wire interface.
#[derive(Debug, thiserror::Error)]
pub enum CommandError {
    /// The text is longer than [`MAX_COMMAND_TEXT_BYTES`].
    #[error("{len} bytes, more than the {} accepted", MAX_COMMAND_TEXT_BYTES)]
    TooLong {
        /// Its length (bytes).
        len: usize,
    },
    /// Not a grasp word (the text as an [`excerpt`]).
    #[error("'{0}': expected start, release or hold")]
    NotAGraspWord(String),
    /// An empty profile path.
    #[error("empty profile path")]
    EmptyProfilePath,
    /// A profile path with a NUL character.
    #[error("the profile path contains a NUL character")]
    NulInProfilePath,
    /// The profile file or the object spec (vm-grasp's error names the file or field).
    #[error(transparent)]
    Grasp(#[from] vm_grasp::GraspError),
    /// An object size above [`MAX_OBJECT_SIZE_M`].
    #[error("size {size} m is larger than {} m", MAX_OBJECT_SIZE_M)]
    ObjectTooLarge {
        /// The size parameter (m).
        size: f64,
    },
    /// A position that is not finite.
    #[error("position {0:?} is not finite")]
    PositionNotFinite([f64; 3]),
    /// A position farther than [`MAX_OBJECT_DISTANCE_M`] from the hand.
    #[error("position {position:?} is {distance:.3} m from the hand, more than {} m", MAX_OBJECT_DISTANCE_M)]
    ObjectTooFar {
        /// The position (m).
        position: [f64; 3],
        /// Its distance from the hand's origin (m).
        distance: f64,
    },
    /// Orientation angles that are not finite.
    #[error("rpy {0:?} is not finite")]
    RpyNotFinite([f64; 3]),
    /// `layout.data_offset` beyond the data.
    #[error("data_offset {offset} is beyond the {len} data values")]
    DataOffset {
        /// `layout.data_offset`.
        offset: usize,
        /// `data.len()`.
        len: usize,
    },
    /// An object array of a length that names no primitive.
    #[error("{0} values: expected [size…] or [size…, x, y, z, roll, pitch, yaw] with 1 (sphere), 2 (cylinder) or 3 (box) size values")]
    ArrayLength(usize),
    /// An object array value that is not finite.
    #[error("value {index} is not finite ({value})")]
    NotFinite {
        /// Its index (after `data_offset`).
        index: usize,
        /// The value.
        value: f64,
    },
    /// `layout.dim[0].label` names another primitive than the length does.
    #[error("label '{label}' but {sizes} size values mean a {kind}")]
    LabelDisagrees {
        /// The label.
        label: String,
        /// Size values given.
        sizes: usize,
        /// The primitive they mean.
        kind: &'static str,
    },
    /// The DDS message could not be decoded.
    #[error("undecodable: {0}")]
    Undecodable(String),
}

/// Rejects a command text longer than [`MAX_COMMAND_TEXT_BYTES`] before it is parsed.
pub fn check_text_size(text: &str) -> Result<(), CommandError> {
    if text.len() > MAX_COMMAND_TEXT_BYTES {
        return Err(CommandError::TooLong { len: text.len() });
    }
    Ok(())
}

/// `/hand_daemon/grasp`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GraspCommand {
    /// Start (or restart) the grasp from the pre-shape.
    Start,
    /// Release: back to the pre-shape.
    Release,
    /// Hold the current commands.
    Hold,
}

impl GraspCommand {
    /// Message spelling.
    pub fn as_str(&self) -> &'static str {
        match self {
            GraspCommand::Start => "start",
            GraspCommand::Release => "release",
            GraspCommand::Hold => "hold",
        }
    }
}

/// A validated run-time command for the control loop.
#[derive(Clone, Debug)]
pub enum RuntimeCommand {
    /// Start, release or hold.
    Grasp(GraspCommand),
    /// Switch to the profile in this file: read and validated by the consumer, off the I/O
    /// thread ([`load_profile`]), which then sends a [`RuntimeCommand::SwitchProfile`].
    ProfilePath(PathBuf),
    /// Switch to another profile; it has been read and validated already.
    SwitchProfile {
        /// The path as received.
        path: PathBuf,
        /// The loaded profile.
        profile: Box<Profile>,
    },
    /// Replace the object (size, and pose if given; without a pose the controller's placement
    /// policy applies). Sizes and pose are validated; whether the running controller can use
    /// this primitive is the consumer's check (`Profile::with_object`).
    SetObject(ObjectPlacement),
}

impl RuntimeCommand {
    /// A one-line description (for logs and the command-result topic).
    pub fn describe(&self) -> String {
        match self {
            RuntimeCommand::Grasp(g) => format!("grasp {}", g.as_str()),
            RuntimeCommand::ProfilePath(path) => format!("profile {}", excerpt(&path.to_string_lossy(), MAX_ECHO_CHARS)),
            RuntimeCommand::SwitchProfile { path, profile } => {
                format!(
                    "profile {} ({})",
                    excerpt(&path.to_string_lossy(), MAX_ECHO_CHARS),
                    profile.config.params.kind()
                )
            }
            RuntimeCommand::SetObject(o) => {
                let size = match o.spec {
                    ObjectSpec::Cylinder { radius, half_length } => format!("cylinder radius={radius} half_length={half_length}"),
                    ObjectSpec::Sphere { radius } => format!("sphere radius={radius}"),
                    ObjectSpec::Box { half_extents: [t, w, h] } => format!("box half_extents={t}/{w}/{h}"),
                };
                match (o.position, o.rpy) {
                    (Some(p), r) => {
                        let r = r.unwrap_or([0.0; 3]);
                        format!("object {size} position={}/{}/{} rpy={}/{}/{}", p[0], p[1], p[2], r[0], r[1], r[2])
                    }
                    (None, _) => format!("object {size} (placement policy)"),
                }
            }
        }
    }
}

/// `start` | `release` | `hold` (surrounding white space and case ignored).
pub fn parse_grasp(text: &str) -> Result<RuntimeCommand, CommandError> {
    check_text_size(text)?;
    let g = match text.trim().to_ascii_lowercase().as_str() {
        "start" => GraspCommand::Start,
        "release" => GraspCommand::Release,
        "hold" => GraspCommand::Hold,
        _ => return Err(CommandError::NotAGraspWord(excerpt(text, MAX_ECHO_CHARS))),
    };
    Ok(RuntimeCommand::Grasp(g))
}

/// A profile path (surrounding white space ignored): checked for form only here, so that the
/// thread taking commands from DDS never opens a file; [`load_profile`] reads it.
pub fn parse_profile(text: &str) -> Result<RuntimeCommand, CommandError> {
    check_text_size(text)?;
    let path = text.trim();
    if path.is_empty() {
        return Err(CommandError::EmptyProfilePath);
    }
    if path.contains('\0') {
        return Err(CommandError::NulInProfilePath);
    }
    Ok(RuntimeCommand::ProfilePath(PathBuf::from(path)))
}

/// Reads and validates the profile a [`RuntimeCommand::ProfilePath`] names (a regular file of
/// at most [`vm_grasp::profile::MAX_PROFILE_BYTES`], read within
/// [`vm_core::text_file::READ_TIME_LIMIT`]; a FIFO, device or directory is refused without
/// blocking). Call it off the I/O and control threads.
pub fn load_profile(path: &Path) -> Result<RuntimeCommand, CommandError> {
    let profile = Profile::load(path)?;
    Ok(RuntimeCommand::SwitchProfile {
        path: path.to_owned(),
        profile: Box::new(profile),
    })
}

fn check_placement(o: ObjectPlacement) -> Result<RuntimeCommand, CommandError> {
    o.spec.validate()?;
    let sizes: &[f64] = match &o.spec {
        ObjectSpec::Cylinder { radius, half_length } => &[*radius, *half_length],
        ObjectSpec::Sphere { radius } => std::slice::from_ref(radius),
        ObjectSpec::Box { half_extents } => half_extents,
    };
    if let Some(v) = sizes.iter().find(|v| **v > MAX_OBJECT_SIZE_M) {
        return Err(CommandError::ObjectTooLarge { size: *v });
    }
    if let Some(p) = o.position {
        if p.iter().any(|v| !v.is_finite()) {
            return Err(CommandError::PositionNotFinite(p));
        }
        let d = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        if d > MAX_OBJECT_DISTANCE_M {
            return Err(CommandError::ObjectTooFar { position: p, distance: d });
        }
    }
    if let Some(r) = o.rpy {
        if r.iter().any(|v| !v.is_finite()) {
            return Err(CommandError::RpyNotFinite(r));
        }
    }
    Ok(RuntimeCommand::SetObject(o))
}

/// The object as `std_msgs/Float64MultiArray`. `data` (after `layout.data_offset` elements) is
///
/// | length | meaning (m, rad) |
/// |---|---|
/// | 1 / 7 | sphere: `[radius]` / `[radius, x, y, z, roll, pitch, yaw]` |
/// | 2 / 8 | cylinder (axis = object x): `[radius, half_length]` / `[…, x, y, z, roll, pitch, yaw]` |
/// | 3 / 9 | box: `[half_t, half_w, half_h]` / `[…, x, y, z, roll, pitch, yaw]` |
///
/// Without the six pose values the controller's placement policy places the object. If
/// `layout.dim[0].label` is `sphere`, `cylinder` or `box` it must agree with the length.
pub fn parse_object_array(m: &Float64MultiArray) -> Result<RuntimeCommand, CommandError> {
    let offset = m.layout.data_offset as usize;
    let data = m.data.get(offset..).ok_or(CommandError::DataOffset { offset, len: m.data.len() })?;
    let (n_size, posed) = match data.len() {
        n @ 1..=3 => (n, false),
        n @ 7..=9 => (n - 6, true),
        n => return Err(CommandError::ArrayLength(n)),
    };
    if let Some(i) = data.iter().position(|v| !v.is_finite()) {
        return Err(CommandError::NotFinite { index: i, value: data[i] });
    }
    let spec = match n_size {
        1 => ObjectSpec::Sphere { radius: data[0] },
        2 => ObjectSpec::Cylinder {
            radius: data[0],
            half_length: data[1],
        },
        _ => ObjectSpec::Box {
            half_extents: [data[0], data[1], data[2]],
        },
    };
    if let Some(label) = m.layout.dim.first().map(|d| d.label.trim()).filter(|l| !l.is_empty()) {
        if ["sphere", "cylinder", "box"].contains(&label) && label != spec.kind() {
            return Err(CommandError::LabelDisagrees {
                label: label.to_owned(),
                sizes: n_size,
                kind: spec.kind(),
            });
        }
    }
    let (position, rpy) = if posed {
        let p = &data[n_size..];
        (Some([p[0], p[1], p[2]]), Some([p[3], p[4], p[5]]))
    } else {
        (None, None)
    };
    check_placement(ObjectPlacement { spec, position, rpy })
}

/// The object in the command line's `--object` syntax, e.g.
/// `cylinder:radius=0.03,half_length=0.1,position=0.02/0/0.1,rpy=0/0/0`.
pub fn parse_object_spec(text: &str) -> Result<RuntimeCommand, CommandError> {
    check_text_size(text)?;
    let o = ObjectPlacement::parse(text.trim())?;
    check_placement(o)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msg::{MultiArrayDimension, MultiArrayLayout};

    fn array(data: &[f64]) -> Float64MultiArray {
        Float64MultiArray {
            layout: MultiArrayLayout::default(),
            data: data.to_vec(),
        }
    }

    #[test]
    fn grasp_words() {
        assert!(matches!(parse_grasp("start"), Ok(RuntimeCommand::Grasp(GraspCommand::Start))));
        assert!(matches!(
            parse_grasp(" Release\n"),
            Ok(RuntimeCommand::Grasp(GraspCommand::Release))
        ));
        assert!(matches!(parse_grasp("HOLD"), Ok(RuntimeCommand::Grasp(GraspCommand::Hold))));
        for bad in ["", "go", "start now", "stop"] {
            let e = parse_grasp(bad).unwrap_err().to_string();
            assert!(e.contains("expected start, release or hold"), "{bad}: {e}");
        }
    }

    #[test]
    fn profile_is_loaded_and_validated() {
        let path = vm_grasp::project_path("configs/hand-centric_power-sphere.toml");
        let RuntimeCommand::ProfilePath(p) = parse_profile(&format!(" {}\n", path.display())).unwrap() else {
            panic!("a path")
        };
        assert_eq!(p, path);
        match load_profile(&p).unwrap() {
            RuntimeCommand::SwitchProfile { profile, .. } => {
                assert_eq!(profile.config.params.kind().to_string(), "hand-centric power-sphere")
            }
            other => panic!("{other:?}"),
        }
        let e = load_profile(Path::new("no/such/profile.toml")).unwrap_err().to_string();
        assert!(e.contains("no/such/profile.toml"), "{e}");
        assert!(parse_profile("  ").unwrap_err().to_string().contains("empty"));
        assert!(parse_profile("a\0b").unwrap_err().to_string().contains("NUL"));
        let long = "x".repeat(MAX_COMMAND_TEXT_BYTES + 1);
        assert!(parse_profile(&long).unwrap_err().to_string().contains("more than the 4096"));
        let dir = std::env::temp_dir().join(format!("hd-ros-cmd-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let broken = dir.join("broken.toml");
        std::fs::write(&broken, "[controller]\nstrategy = \"sideways\"\n").unwrap();
        assert!(load_profile(&broken).is_err());
        // Not a regular file, or too large: refused without reading it (or blocking).
        for (path, why) in [(dir.clone(), "a directory"), (PathBuf::from("/dev/zero"), "a character device")] {
            let e = load_profile(&path).unwrap_err().to_string();
            assert!(e.contains(why), "{}: {e}", path.display());
        }
        let big = dir.join("big.toml");
        std::fs::write(&big, vec![b'#'; vm_grasp::profile::MAX_PROFILE_BYTES as usize + 1]).unwrap();
        assert!(load_profile(&big).unwrap_err().to_string().contains("too large"));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn echoes_are_bounded() {
        assert_eq!(excerpt("hold", 10), "hold");
        assert_eq!(excerpt("abcdef", 3), "abc…");
        assert_eq!(excerpt("a\nb", 10), "a\\nb", "control characters are escaped");
        let e = parse_grasp(&"z".repeat(1000)).unwrap_err().to_string();
        assert!(e.len() < 200 && e.contains('…'), "{e}");
        let line = bounded_report("é".repeat(MAX_REPORT_CHARS + 10));
        assert_eq!(line.chars().count(), MAX_REPORT_CHARS + 1);
        assert!(line.ends_with('…'));
        let c = parse_profile(&"p".repeat(1000)).unwrap();
        assert!(c.describe().chars().count() < MAX_ECHO_CHARS + 20, "{}", c.describe());
    }

    #[test]
    fn object_array_layouts() {
        match parse_object_array(&array(&[0.04])).unwrap() {
            RuntimeCommand::SetObject(o) => {
                assert_eq!(o.spec, ObjectSpec::Sphere { radius: 0.04 });
                assert_eq!(o.position, None);
            }
            other => panic!("{other:?}"),
        }
        match parse_object_array(&array(&[0.03, 0.1, 0.01, 0.02, 0.1, 0.0, 0.0, 1.57])).unwrap() {
            RuntimeCommand::SetObject(o) => {
                assert_eq!(
                    o.spec,
                    ObjectSpec::Cylinder {
                        radius: 0.03,
                        half_length: 0.1
                    }
                );
                assert_eq!(o.position, Some([0.01, 0.02, 0.1]));
                assert_eq!(o.rpy, Some([0.0, 0.0, 1.57]));
            }
            other => panic!("{other:?}"),
        }
        match parse_object_array(&array(&[0.015, 0.065, 0.05, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0])).unwrap() {
            RuntimeCommand::SetObject(o) => assert_eq!(
                o.spec,
                ObjectSpec::Box {
                    half_extents: [0.015, 0.065, 0.05]
                }
            ),
            other => panic!("{other:?}"),
        }
        // data_offset skips padding.
        let mut padded = array(&[9.0, 0.04]);
        padded.layout.data_offset = 1;
        assert!(parse_object_array(&padded).is_ok());
    }

    #[test]
    fn bad_objects_are_rejected_with_a_reason() {
        for (data, why) in [
            (&[][..], "0 values"),
            (&[0.1, 0.2, 0.3, 0.4][..], "4 values"),
            (&[-0.04][..], "radius"),
            (&[0.0, 0.1][..], "radius"),
            (&[f64::NAN][..], "not finite"),
            (&[0.04, 0.0, 0.0, f64::INFINITY, 0.0, 0.0, 0.0][..], "not finite"),
            (&[0.9][..], "larger than"),
            (&[0.04, 5.0, 0.0, 0.0, 0.0, 0.0, 0.0][..], "from the hand"),
        ] {
            let e = parse_object_array(&array(data)).unwrap_err().to_string();
            assert!(e.contains(why), "{data:?}: {e}");
        }
        let mut labelled = array(&[0.04]);
        labelled.layout.dim.push(MultiArrayDimension {
            label: "box".into(),
            size: 1,
            stride: 1,
        });
        assert!(parse_object_array(&labelled).unwrap_err().to_string().contains("label 'box'"));
        let mut offset = array(&[0.04]);
        offset.layout.data_offset = 5;
        assert!(parse_object_array(&offset).unwrap_err().to_string().contains("data_offset"));
    }

    #[test]
    fn object_spec_strings() {
        match parse_object_spec("sphere:radius=0.04,position=0.03/-0.01/0.08").unwrap() {
            RuntimeCommand::SetObject(o) => {
                assert_eq!(o.spec, ObjectSpec::Sphere { radius: 0.04 });
                assert_eq!(o.position, Some([0.03, -0.01, 0.08]));
            }
            other => panic!("{other:?}"),
        }
        assert!(parse_object_spec("cone:radius=1").unwrap_err().to_string().contains("cone"));
        assert!(parse_object_spec("sphere:radius=-1").is_err());
        // Beyond the profile range of a coordinate (±2 m), or within it but too far from the hand.
        let e = parse_object_spec("sphere:radius=0.04,position=9/0/0").unwrap_err().to_string();
        assert!(e.contains("position[0]") && e.contains("[-2, 2] m"), "{e}");
        assert!(parse_object_spec("sphere:radius=0.04,position=1.5/1.5/0")
            .unwrap_err()
            .to_string()
            .contains("from the hand"));
    }

    #[test]
    fn descriptions() {
        let c = parse_object_spec("box:half_extents=0.01/0.02/0.03").unwrap();
        assert_eq!(c.describe(), "object box half_extents=0.01/0.02/0.03 (placement policy)");
        assert_eq!(parse_grasp("hold").unwrap().describe(), "grasp hold");
    }
}
