//! Effort mode's control path does not allocate: a counting global allocator watches
//! `Controller::step`, `Controller::efforts` and `Controller::set_gravity` of an effort-mode
//! controller (coupling, scaled mechanism, gravity compensation) over many ticks. A binary of
//! its own: the allocator counts per thread, and nothing else runs in this one.

use vm_grasp::vm_core::Vec3;
use vm_grasp::{ActuationParams, Profile, ShadowHand, N_ACTUATORS};

include!("../../vm-core/tests/support/counting_allocator.rs");

#[test]
fn effort_mode_step_and_efforts_allocate_nothing() {
    // the instrument works
    assert_eq!(
        allocations_in(|| {
            std::hint::black_box(Vec::<u64>::with_capacity(8));
        }),
        1
    );
    let hand = ShadowHand::project_default().unwrap();
    for name in ["object-centric_medium-wrap", "feedback_medium-wrap", "hand-centric_lateral-pinch"] {
        let mut p = Profile::load(vm_grasp::project_path(&format!("configs/{name}.toml"))).unwrap();
        p.config.actuation = ActuationParams {
            gravity_compensation: true,
            ..ActuationParams::effort()
        };
        let mut c = p.controller(&hand).unwrap();
        let mut q = *c.pre_shape();
        let qd = [0.0; vm_grasp::N_JOINTS];
        let mut efforts = [0.0; N_ACTUATORS];
        let mut sum = 0.0;
        c.step(0.0, &q, &qd).unwrap(); // warm-up
        let n = allocations_in(|| {
            for k in 1..600 {
                q[3] = 0.2 + 0.1 * (k as f64 * 0.01).sin();
                c.step(k as f64 * 0.008, &q, &qd).unwrap();
                c.efforts(&mut efforts);
                sum += efforts[3];
                if k % 50 == 0 {
                    c.set_gravity(Vec3::new(0.0, (k as f64).sin(), -9.81)).unwrap();
                }
            }
        });
        assert_eq!(n, 0, "{name}: {n} allocations");
        assert!(sum.is_finite() && sum != 0.0, "{name}: efforts ran ({sum})");
    }
}
