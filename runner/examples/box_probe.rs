//! Replays one contact sphere against the terrain's solids internal step by internal step: which face of which box
//! it meets, its centre's depth inside the box, speed, normal and tangential force, and the leg's toe switch.
//! Written to see why Patrush's right hind toe jams in E2's box (plant/src/terrain.rs, `sphere_vs_box`).
//!
//! `cargo run --release -p spinal-runner --example box_probe -- --scenario scenarios/experiments/E02.toml
//!  [--contact rh_toe] [--from 1.0] [--to 1.5] [--every 1] [--set KEY=VALUE]...`
//!
//! `--every N` prints every N-th internal step (default every one while the sphere touches a solid). `--swings`
//! prints instead, for every foot sphere, each flight from lift-off to touchdown with its centre's highest point
//! (how high the swing carries the toe, against the box's height) and where it lands (x, y and the centre's
//! height: 8 mm on the ground, 28 mm on a 20 mm box's top). `--anywhere` prints the sphere away from the
//! boxes too (where a leg's stance and lift-off lie before the box; the box columns then read "out").

mod probe_args;

fn main() {
    let args = probe_args::ProbeArgs::from_env();
    let scenario = args.scenario();
    let name = args.value("--contact").unwrap_or("rh_toe").to_string();
    let from: f64 = args.number("--from", 1.0);
    let to: f64 = args.number("--to", 1.5);
    let every: usize = args.number("--every", 1);
    let mut lp = scenario.build().expect("build");
    let k = lp
        .plant
        .robot()
        .contacts
        .iter()
        .position(|c| c.name == name)
        .expect("--contact names a contact sphere");
    let sphere = lp.plant.robot().contacts[k].clone();
    let material = lp.plant.terrain().spec.material;
    println!(
        "material: k {} N/m, λ {} s/m, μ {}, k_t {} N/m, c_t {} N s/m; internal step {} s",
        material.stiffness,
        material.damping,
        material.friction,
        material.tangential_stiffness,
        material.tangential_damping,
        lp.plant.config().internal_step
    );
    let boxes: Vec<_> = lp.plant.terrain().boxes().collect();
    let h = lp.plant.config().internal_step;
    let substeps = (lp.period / h).ceil() as usize;
    if !args.flag("--swings") {
        println!(
            "t        centre x,z (mm)      v x,z (m/s)   inside: gap to faces -x,+x,+z (mm)  normal        depth mm  Fn N     Ft N    slip toe"
        );
    }
    let swings = args.flag("--swings");
    let anywhere = args.flag("--anywhere");
    let feet: Vec<usize> = (0..lp.plant.robot().contacts.len())
        .filter(|&i| lp.plant.robot().contacts[i].role == spinal_plant::robot::ContactRole::Foot)
        .collect();
    // Per foot sphere: lift-off time and the highest centre (z, x) since.
    let mut flight: Vec<Option<(f64, f64, f64)>> = vec![None; feet.len()];
    let mut n = 0usize;
    while lp.plant.time() < to {
        let t_k = (lp.plant.time() / lp.period).round() as u64;
        lp.schedule
            .apply_due(t_k, lp.period, &mut lp.plant, &mut lp.controller)
            .expect("events");
        let sensors = lp.plant.sensors();
        let commands = lp.controller.step(&sensors, lp.period);
        lp.plant.hold_commands(&commands).expect("commands");
        let toe = sensors.legs[sphere.leg.expect("a leg's sphere") as usize].toe_contact;
        for _ in 0..substeps {
            if let Err(e) = lp.plant.advance(lp.period / substeps as f64) {
                println!("stopped: {e}");
                return;
            }
            let t = lp.plant.time();
            if swings {
                for (j, &i) in feet.iter().enumerate() {
                    let c = &lp.plant.robot().contacts[i];
                    let p = lp.plant.kinematics().pose[c.body].point_to_world(&c.position);
                    let active = lp.plant.contacts()[i].active;
                    match (&mut flight[j], active) {
                        (None, false) => flight[j] = Some((t, p.z, p.x)),
                        (Some(f), false) if p.z > f.1 => (f.1, f.2) = (p.z, p.x),
                        (Some(f), true) => {
                            if t >= from && t - f.0 > 0.02 {
                                println!(
                                    "{:7} {:.3}..{:.3} s  peak centre {:5.1} mm at x {:6.3} m, lands at x {:6.3} y {:+6.3} m z {:5.1} mm",
                                    c.name,
                                    f.0,
                                    t,
                                    f.1 * 1e3,
                                    f.2,
                                    p.x,
                                    p.y,
                                    p.z * 1e3
                                );
                            }
                            flight[j] = None;
                        }
                        _ => {}
                    }
                }
                continue;
            }
            if t < from {
                continue;
            }
            let pose = &lp.plant.kinematics().pose[sphere.body];
            let center = pose.point_to_world(&sphere.position);
            let near = boxes.iter().find(|(lo, hi)| {
                (0..3)
                    .all(|i| center[i] > lo[i] - sphere.radius && center[i] < hi[i] + sphere.radius)
            });
            let far = (Default::default(), Default::default());
            let Some((lo, hi)) = near.or(anywhere.then_some(&far)) else {
                continue;
            };
            n += 1;
            if !n.is_multiple_of(every) {
                continue;
            }
            let c = &lp.plant.contacts()[k];
            let v = lp.plant.kinematics().point_velocity(sphere.body, &center);
            let inside = (0..3).all(|i| center[i] > lo[i] && center[i] < hi[i]);
            let gaps = if inside {
                format!(
                    "in {:5.1} {:5.1} {:5.1}",
                    (center.x - lo.x) * 1e3,
                    (hi.x - center.x) * 1e3,
                    (hi.z - center.z) * 1e3
                )
            } else {
                "out".to_string()
            };
            let tangential = c.force - c.normal * c.force.dot(&c.normal);
            println!(
                "{t:.4}  {:7.1} {:6.1}   {:6.3} {:6.3}   {gaps:28}  {:5.2} {:5.2} {:5.2}  {:6.2}  {:7.1}  {:6.1}  {}  {}",
                center.x * 1e3,
                center.z * 1e3,
                v.x,
                v.z,
                c.normal.x,
                c.normal.y,
                c.normal.z,
                c.depth * 1e3,
                c.normal_force,
                tangential.norm(),
                if c.slipping { "s" } else { "-" },
                if toe { "T" } else { "-" },
            );
        }
    }
}
