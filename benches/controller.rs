//! `cargo bench`: the controller step for the 23-DOF robot with 11 contacts.
fn main() {
    match palpate::bench::controller_step(20_000) {
        Ok(t) => println!(
            "controller step ({} dof, {} contacts): mean {:.2} µs, median {:.2} µs, p99 {:.2} µs",
            t.dof, t.contacts, t.mean_us, t.median_us, t.p99_us
        ),
        Err(e) => {
            eprintln!("bench failed: {e}");
            std::process::exit(1);
        }
    }
}
