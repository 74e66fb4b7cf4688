//! End-to-end tests of the `hand-daemon` binary.

use std::process::Command;

fn hand_daemon() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hand-daemon"));
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    c
}

#[test]
fn info_lists_the_hand_joints_in_q_order() {
    let out = hand_daemon().arg("info").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("33 frames, 24 degrees of freedom"), "{text}");
    let wrj2 = text.find("rh_WRJ2").unwrap();
    let thj1 = text.find("rh_THJ1").unwrap();
    assert!(wrj2 < thj1);
}

#[test]
fn info_names_a_missing_file() {
    let out = hand_daemon().args(["info", "--urdf", "no/such.urdf"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no/such.urdf"));
}

#[test]
fn help_documents_every_flag() {
    let out = hand_daemon().args(["info", "--help"]).output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("--urdf") && text.contains("The URDF file to load"), "{text}");
}
