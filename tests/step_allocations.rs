//! Issue 16: the controller step of the 23-DOF robot with 11 contacts (also with two joints
//! held at a limit, issue 28), and the replay's
//! model evaluation that feeds it, make no heap allocation once their buffers are sized
//! (the figures `palpate bench` prints, checked here with the same counting allocator
//! installed in this test binary). One test: the counters are global, so two measurements
//! must not overlap.
#[global_allocator]
static ALLOC: palpate::bench::CountingAlloc = palpate::bench::CountingAlloc;

#[test]
fn the_controller_step_and_the_model_evaluation_allocate_nothing() {
    let t = palpate::bench::controller_step(200).unwrap();
    assert_eq!((t.dof, t.contacts), (23, 11));
    assert_eq!(t.allocations_per_step, Some(0.0));
    // The same with two joints held at a limit (the joint-limit level of issue 28).
    let t = palpate::bench::controller_step_held(200).unwrap();
    assert_eq!(t.held_joints, 2);
    assert_eq!(t.allocations_per_step, Some(0.0));
    // Setting the replay's model to a logged state and evaluating the controller's input
    // into the reused input (kinematics, 11 contact Jacobians, desired points, M, bias).
    let m = palpate::bench::model_evaluation(200).unwrap();
    assert_eq!(m.allocations_per_step, Some(0.0));
}
