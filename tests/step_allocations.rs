//! Issue 16: the controller step of the 23-DOF robot with 11 contacts makes no heap
//! allocation once its buffers are sized (the figure `palpate bench` prints, checked here
//! with the same counting allocator installed in this test binary).
#[global_allocator]
static ALLOC: palpate::bench::CountingAlloc = palpate::bench::CountingAlloc;

#[test]
fn the_controller_step_allocates_nothing() {
    let t = palpate::bench::controller_step(200).unwrap();
    assert_eq!((t.dof, t.contacts), (23, 11));
    assert_eq!(t.allocations_per_step, Some(0.0));
}
