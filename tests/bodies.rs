//! Bodies: obstacles hold, avoiders keep clear of them, shadows hide lights, overlaps stay
//! small, results do not depend on threads or restores, and bad obstacles are refused. The
//! distances here are computed by the tests' own brute force, apart from the engine's
//! geometry and neighbour index.

use glam::DVec2;
use swarm_core::{ObstacleShape, Parallelism, Pose, Simulation};
use swarm_scenario::Scenario;

use crate::util::{TempDir, load_scenario, scenario_from_text, stderr, swarm, swarm_ok};

/// The distance from `p` to segment `ab`.
fn segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let e = b - a;
    let t = ((p - a).dot(e) / e.length_squared()).clamp(0.0, 1.0);
    (p - (a + t * e)).length()
}

/// Whether `p` lies inside the closed outline `corners` (crossing count).
fn inside(p: DVec2, corners: &[DVec2]) -> bool {
    let mut odd = false;
    for i in 0..corners.len() {
        let (a, b) = (corners[i], corners[(i + 1) % corners.len()]);
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            odd = !odd;
        }
    }
    odd
}

/// The distance from `p` to obstacle `o`, negative when `p` is inside it.
fn signed_distance(p: DVec2, o: &ObstacleShape) -> f64 {
    match o {
        ObstacleShape::Circle { center, radius } => (p - *center).length() - radius,
        ObstacleShape::Segment { a, b } => segment_distance(p, *a, *b),
        _ => {
            let c = o.outline().unwrap();
            let d = (0..c.len())
                .map(|i| segment_distance(p, c[i], c[(i + 1) % c.len()]))
                .fold(f64::INFINITY, f64::min);
            if inside(p, &c) { -d } else { d }
        }
    }
}

/// The clearance of a body of radius `r` at `p`: its distance to the nearest obstacle or
/// wall minus `r` (negative when they overlap), and whether its centre is inside one.
fn clearance(s: &Scenario, p: DVec2, r: f64) -> (f64, bool) {
    let b = &s.config.bounds;
    let mut gap = [p.x - b.min.x, p.y - b.min.y, b.max.x - p.x, b.max.y - p.y]
        .into_iter()
        .fold(f64::INFINITY, f64::min)
        - r;
    let mut centre_inside = false;
    for o in &s.config.bodies.obstacles {
        let d = signed_distance(p, o);
        centre_inside |= d < 0.0;
        gap = gap.min(d - r);
    }
    (gap, centre_inside)
}

/// The largest overlap between any two bodies of radius `r`, by brute force over a grid of
/// cells at least `2r` wide, on a torus of `period` (whose cells tile the period exactly, so
/// that cells across the seam are neighbours) or in the plane.
fn largest_overlap(poses: &[Pose], r: f64, period: Option<f64>) -> f64 {
    let n = period.map(|l| ((l / (2.0 * r)).floor() as i64).max(1));
    let cell = match (period, n) {
        (Some(l), Some(n)) => l / n as f64,
        _ => 2.0 * r,
    };
    let key_of = |x: f64| {
        let k = (x / cell).floor() as i64;
        n.map_or(k, |n| k.rem_euclid(n))
    };
    let mut cells: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
    for (i, p) in poses.iter().enumerate() {
        cells
            .entry((key_of(p.position.x), key_of(p.position.y)))
            .or_default()
            .push(i);
    }
    let image = |d: f64| match period {
        Some(l) => d - l * (d / l).round(),
        None => d,
    };
    let mut worst: f64 = 0.0;
    for (i, p) in poses.iter().enumerate() {
        let (cx, cy) = (key_of(p.position.x), key_of(p.position.y));
        let mut seen = Vec::new();
        for dy in -1..=1 {
            for dx in -1..=1 {
                let mut key = (cx + dx, cy + dy);
                if let Some(n) = n {
                    key = (key.0.rem_euclid(n), key.1.rem_euclid(n));
                }
                if seen.contains(&key) {
                    continue;
                }
                seen.push(key);
                for &j in cells.get(&key).into_iter().flatten() {
                    if j <= i {
                        continue;
                    }
                    let q = poses[j].position;
                    let d = DVec2::new(image(q.x - p.position.x), image(q.y - p.position.y));
                    worst = worst.max(2.0 * r - d.length());
                }
            }
        }
    }
    worst
}

/// The arena's obstacles and walls with its 100 avoiders alone.
fn avoiders_in_the_arena() -> Scenario {
    let text = std::fs::read_to_string(crate::util::scenario("arena.ron")).unwrap();
    let text: String = text
        .lines()
        .filter(|l| !l.contains("kind: \"2b\""))
        .map(|l| format!("{l}\n"))
        .collect();
    scenario_from_text("arena_avoiders.ron", &text)
}

/// 100 seeded avoiders in the arena, 5,000 steps: no centre ever inside an obstacle, no
/// body ever into one or through a wall, and at least 95 that never touch one.
#[test]
fn obstacles_hold_and_avoiders_keep_clear_of_them() {
    let s = avoiders_in_the_arena();
    assert_eq!(s.n_agents, 100);
    let r = 0.5 * s.config.kinds.0[0].body_diameter;
    let mut sim = Simulation::new(s.config.clone(), s.initial_state());
    let mut touched = [false; 100];
    let mut deepest: f64 = 0.0;
    let mut contacts = 0;
    for _ in 0..5000 {
        sim.tick();
        contacts += sim.contact_counts().obstacle;
        for (i, p) in sim.poses().iter().enumerate() {
            let (gap, centre_inside) = clearance(&s, p.position, r);
            assert!(!centre_inside, "vehicle {i} inside an obstacle at {p:?}");
            deepest = deepest.max(-gap);
            // A body pushed back rests on the surface: within rounding of touching.
            touched[i] |= gap <= 1e-9;
        }
    }
    let clear = touched.iter().filter(|t| !**t).count();
    eprintln!(
        "arena: {clear} of 100 avoiders never touched; deepest overlap {deepest:e}; {contacts} obstacle contacts"
    );
    assert!(deepest <= 1e-9, "a body entered an obstacle by {deepest}");
    assert!(
        clear >= 95,
        "only {clear} avoiders never touched an obstacle"
    );
}

/// The 2b vehicle of `shadow.ron` faces a light hidden behind a wall and reads exactly 0;
/// without shadows it would read it. Once past the wall's end it sees the light and turns to
/// it.
#[test]
fn a_light_behind_a_wall_is_unseen_until_the_vehicle_passes_the_wall() {
    let s = load_scenario("shadow");
    let light = s.config.sources.0[0].position;
    let mut sim = Simulation::new(s.config.clone(), s.initial_state());
    assert_eq!(&sim.readings()[0][..2], &[0.0, 0.0]);
    let mut lit = s.config.clone();
    lit.bodies.occlusion = false;
    let mut unshadowed = Simulation::new(lit, s.initial_state());
    assert!(unshadowed.readings()[0][0] > 1.0);
    let mut seen_at = None;
    let mut nearest = f64::INFINITY;
    for step in 0..s.steps() {
        let reading = sim.readings()[0];
        let pose = sim.poses()[0];
        if reading[0] > 0.0 || reading[1] > 0.0 {
            seen_at.get_or_insert((step, pose));
        } else if seen_at.is_none() {
            // Still hidden: still heading straight on.
            assert_eq!(
                pose.heading, 0.0,
                "turned at step {step} without seeing the light"
            );
        }
        nearest = nearest.min((pose.position - light).length());
        sim.tick();
    }
    let (step, pose) = seen_at.expect("the light never came into view");
    eprintln!("shadow: the light came into view at step {step}, at {pose:?}; nearest {nearest}");
    assert!(pose.position.x > 1.5, "seen too early, from {pose:?}");
    assert!(nearest < 0.1, "the vehicle came no nearer than {nearest}");
}

/// A crowd at an area fraction of 0.3 on a torus, and in a walled box: placed apart, as
/// contacts place groups, and after every step no two bodies overlap by more than 1% of D.
#[test]
fn overlaps_stay_under_one_percent_of_a_diameter() {
    for boundary in ["Torus", "Walls"] {
        let text = format!(
            "(steps: 200, seed: 3, world: (min: (x: 0.0, y: 0.0), max: (x: 8.86, y: 8.86), boundary: {boundary}),
              kinds: [(name: \"wanderer\", sensors: [(position: (x: 0.05, y: 0.0), gain: 0.0)],
                       wiring: [[0.0, 0.0]], bias: [1.0, 1.0])],
              noise: (heading: 0.3),
              vehicles: [(kind: \"wanderer\", count: 3000, region: (min: (x: 0.0, y: 0.0), max: (x: 8.86, y: 8.86)))],
              contacts: (iterations: 24))"
        );
        let s = scenario_from_text("crowd.ron", &text);
        let period = (boundary == "Torus").then_some(8.86);
        let mut sim = Simulation::new(s.config.clone(), s.initial_state());
        let d = 0.1;
        let initial = largest_overlap(&sim.poses(), 0.05, period);
        // Nor does any body start past a wall.
        let start = sim.overlaps();
        assert_eq!((start.vehicles, start.obstacles), (0.0, 0.0), "{boundary}");
        let mut settled: f64 = 0.0;
        let mut pairs = Vec::new();
        for step in 0..200 {
            sim.tick();
            pairs.push(sim.contact_counts().vehicle_pairs);
            let worst = largest_overlap(&sim.poses(), 0.05, period);
            // The engine's own measure agrees with this one, and sees no body past a wall.
            let measured = sim.overlaps();
            assert!(
                (measured.vehicles * d - worst).abs() < 1e-12,
                "{boundary}, step {step}: {measured:?} against {worst}"
            );
            assert_eq!(measured.centres_inside, 0, "{boundary}, step {step}");
            assert!(
                measured.obstacles < 1e-9,
                "{boundary}, step {step}: {measured:?}"
            );
            settled = settled.max(worst);
        }
        eprintln!(
            "{boundary}: largest overlap at the start {:.3} D, after any step {:.5} D; pairs in contact after step 1 {}, largest {}",
            initial / d,
            settled / d,
            pairs[0],
            pairs.iter().max().unwrap()
        );
        assert_eq!(initial, 0.0, "{boundary}: the group did not start apart");
        assert!(settled <= 0.01 * d, "{boundary}: {settled} overlap");
        assert!(
            pairs[0] > 0,
            "{boundary}: the test needs contacts from the first step"
        );
    }
}

/// Two groups sharing a region, each within the density that validation allows but together
/// past the point where random placement jams: the first starts apart, the second's vehicles
/// that find no room start overlapping, and no body starts in the obstacle.
#[test]
fn vehicles_that_find_no_room_start_overlapping_clear_of_the_obstacles() {
    let group =
        "(kind: \"wanderer\", count: 600, region: (min: (x: 0.0, y: 0.0), max: (x: 4.0, y: 4.0)))";
    let text = format!(
        "(steps: 1, seed: 2, world: (min: (x: 0.0, y: 0.0), max: (x: 4.0, y: 4.0), boundary: Torus),
          kinds: [(name: \"wanderer\", sensors: [(position: (x: 0.05, y: 0.0), gain: 0.0)],
                   wiring: [[0.0, 0.0]], bias: [1.0, 1.0])],
          obstacles: [Circle(center: (x: 2.0, y: 2.0), radius: 0.5)],
          vehicles: [{group}, {group}],
          contacts: (iterations: 4))"
    );
    let s = scenario_from_text("shared.ron", &text);
    let (state, report) = s.initial_state_with_report();
    let poses: Vec<Pose> = state.agents.iter().map(|a| a.pose).collect();
    assert_eq!(poses.len(), 1200);
    let first = largest_overlap(&poses[..600], 0.05, Some(4.0));
    let all = largest_overlap(&poses, 0.05, Some(4.0));
    let start = Simulation::new(s.config.clone(), s.initial_state()).overlaps();
    // The vehicles that overlap one placed before them (a lower id), every pair tried.
    let image = |d: f64| d - 4.0 * (d / 4.0).round();
    let crowded = (0..poses.len())
        .filter(|&i| {
            let p = poses[i].position;
            poses[..i].iter().any(|q| {
                let d = DVec2::new(image(p.x - q.position.x), image(p.y - q.position.y));
                d.length() < 0.1
            })
        })
        .count() as u64;
    eprintln!(
        "first group {first:e}, both {all:e}, {start:?}, {crowded} crowded, report {report:?}"
    );
    assert_eq!(first, 0.0);
    assert!(all > 0.0, "the second group found room for every vehicle");
    assert_eq!((start.obstacles, start.centres_inside), (0.0, 0));
    assert_eq!(report.overlapping, crowded);
    // `swarm run` says how many start overlapping.
    let dir = TempDir::new("bodies-crowded");
    let run = |name: &str, text: &str| {
        let path = dir.write(&format!("{name}.ron"), text);
        let out = swarm([
            "run".as_ref(),
            path.as_os_str(),
            "--out".as_ref(),
            dir.join(name).as_os_str(),
        ]);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        stderr(&out)
    };
    let want = format!(
        "warning: {crowded} vehicles found no spot clear of the others in 1000 draws and start overlapping"
    );
    let said = run("shared", &text);
    assert!(said.contains(&want), "{said}");
    // One group alone finds room for every vehicle, and nothing is said.
    let said = run("alone", &text.replace(&format!("{group}, {group}"), group));
    assert!(!said.contains("warning"), "{said}");
}

/// One step of still vehicles packed at twice the area fraction of `crowd_1m.ron`, where
/// deep overlaps push bodies past their neighbours' cells within the rounds: the engine's
/// contact rounds equal the rule applied over every pair, on a torus and in an open world.
/// The seed draws the groups' placement, so `with_seed` checks it again: a seed under which a
/// group vehicle finds no spot clear of the obstacles is refused, as `seed:` is in the file.
#[test]
fn a_seed_that_leaves_no_room_is_refused_by_with_seed() {
    let path = std::path::Path::new("narrow.ron");
    let load = |seed: u64, edge: f64| {
        let text = format!(
            "(steps: 5, seed: {seed}, obstacles: [Box(min: (x: -1.0, y: -1.0), max: (x: {edge}, y: 3.0))], \
             vehicles: [(kind: \"2a\", count: 1, region: (min: (x: 0.0, y: 0.0), max: (x: 1.0, y: 1.0)))])"
        );
        let raw = swarm_scenario::parse_scenario(path, text.as_bytes()).unwrap();
        swarm_scenario::validate(path, raw, swarm_scenario::Limits::default())
    };
    let r = load(0, -0.5).unwrap().config.kinds.0[0].body_radius();
    // Room only in a strip 0.0015 wide at the region's right edge: a draw lands there with
    // probability 0.0015, so 1000 draws miss it about one seed in five.
    let edge = 1.0 - 0.0015 - r;
    let ok = (0..100).find(|&seed| load(seed, edge).is_ok()).unwrap();
    let s = load(ok, edge).unwrap();
    let bad = (0..1000)
        .find(|&seed| s.with_seed(path, seed).is_err())
        .expect("some seed misses the strip");
    let err = s.with_seed(path, bad).unwrap_err().to_string();
    let want = format!(
        "narrow.ron: vehicles[0]: vehicle 0 of the group (id 0) found no spot clear of the obstacles in 1000 draws under seed {bad}"
    );
    assert!(err.starts_with(&want), "{err}");
    assert_eq!(load(bad, edge).unwrap_err().to_string(), err);
    // A seed that finds room places the vehicle clear of the box, as a fresh load does.
    let good = (0..1000)
        .filter(|&seed| seed != ok)
        .find_map(|seed| s.with_seed(path, seed).ok())
        .unwrap();
    let x = good.initial_state().agents[0].pose.position.x;
    assert!(x >= edge + r && x <= 1.0, "{x}");
    let fresh = load(good.seed(), edge).unwrap();
    assert_eq!(fresh.initial_state(), good.initial_state());
}

#[test]
fn contact_rounds_find_every_overlapping_pair() {
    let (side, r, rounds) = (2.0, 0.05, 12);
    for boundary in ["Torus", "Open"] {
        let text = format!(
            "(steps: 1, seed: 5, world: (min: (x: 0.0, y: 0.0), max: (x: {side}, y: {side}), boundary: {boundary}),
              kinds: [(name: \"still\", sensors: [(position: (x: 0.05, y: 0.0), gain: 0.0)],
                       wiring: [[0.0, 0.0]], bias: [0.0, 0.0])],
              vehicles: [(kind: \"still\", count: 300, region: (min: (x: 0.0, y: 0.0), max: (x: {side}, y: {side})))],
              contacts: (iterations: {rounds}, overlapping_start: true))"
        );
        let s = scenario_from_text("packed.ron", &text);
        let mut sim = Simulation::new(s.config.clone(), s.initial_state());
        let mut p: Vec<DVec2> = sim.poses().iter().map(|q| q.position).collect();
        sim.tick();
        let torus = boundary == "Torus";
        let image = |d: f64| {
            if torus {
                d - side * (d / side).round()
            } else {
                d
            }
        };
        let mut farthest: f64 = 0.0;
        let mut across = 0;
        let start = p.clone();
        for _ in 0..rounds {
            let before = p.clone();
            for (i, pi) in p.iter_mut().enumerate() {
                let mut push = DVec2::ZERO;
                for (j, &q) in before.iter().enumerate() {
                    let d = DVec2::new(image(before[i].x - q.x), image(before[i].y - q.y));
                    let len = d.length();
                    if j != i && len < 2.0 * r {
                        push += d * (0.5 * (2.0 * r - len) / len);
                        across += usize::from((before[i] - q).length() > len + 1e-9);
                    }
                }
                *pi += push;
            }
        }
        for (a, b) in p.iter().zip(&start) {
            farthest = farthest.max((*a - *b).length());
        }
        let engine = sim.poses();
        let mut worst: f64 = 0.0;
        for (q, want) in engine.iter().zip(&p) {
            let d = DVec2::new(image(q.position.x - want.x), image(q.position.y - want.y));
            worst = worst.max(d.length());
        }
        eprintln!(
            "{boundary}: farthest move {:.3} D, {across} contacts across the seam, largest difference from every-pair rounds {worst:.2e}",
            farthest / (2.0 * r)
        );
        assert_eq!(across > 0, torus, "{boundary}: contacts across the seam");
        assert!(
            farthest > r,
            "{boundary}: the test needs bodies that move far"
        );
        assert!(worst < 1e-9, "{boundary}: {worst}");
    }
}

/// Scenario `file`, whose one group of 10⁶ vehicles fills its square world of side `side`, cut
/// to `count` vehicles in a world of side `new_side` (the same density when `new_side` is
/// `side` × √(count / 10⁶)).
fn scaled(file: &str, count: u32, side: &str, new_side: &str) -> Scenario {
    let text = std::fs::read_to_string(crate::util::scenario(file)).unwrap();
    assert!(text.contains(side), "{file} has a side of {side}");
    let text = text
        .replace("count: 1000000", &format!("count: {count}"))
        .replace(side, new_side);
    scenario_from_text(&format!("{file}@{count}"), &text)
}

/// Every new scenario gives the same poses on one thread and on the pool, and a simulation
/// restored from a snapshot halfway continues bit for bit.
#[test]
fn bodies_do_not_depend_on_threads_or_restores() {
    let crowd = scaled("crowd_1m.ron", 20000, "161.8", "22.88");
    for (name, s) in [
        ("arena", load_scenario("arena")),
        ("shadow", load_scenario("shadow")),
        ("crowd", crowd),
    ] {
        let run = |par: Parallelism, restore_at: Option<u64>| {
            let mut sim = Simulation::new(s.config.clone(), s.initial_state());
            sim.set_parallelism(par);
            for step in 0..60 {
                if restore_at == Some(step) {
                    let state = sim.snapshot();
                    sim = Simulation::new(s.config.clone(), state);
                    sim.set_parallelism(par);
                }
                sim.tick();
            }
            sim.poses()
        };
        let serial = run(Parallelism::Serial, None);
        assert_eq!(serial, run(Parallelism::Parallel, None), "{name}: threads");
        assert_eq!(
            serial,
            run(Parallelism::Serial, Some(25)),
            "{name}: restore"
        );
    }
}

/// Vehicles are stored in the Z order of their starting positions; the same vehicles spawned
/// one by one in id order, and so stored in id order, give the same bits: contacts (summed
/// over many at once in the packed circles), obstacles and proximity sensors do not depend on
/// storage order.
#[test]
fn bodies_do_not_depend_on_storage_order() {
    let crowd = scaled("crowd_1m.ron", 5000, "161.8", "11.44");
    // Packed so densely that each body sums many contacts, in an order that matters.
    let circles = scaled("bench/circles.ron", 5000, "12.53", "0.886");
    for (name, s) in [
        ("arena", load_scenario("arena")),
        ("crowd", crowd),
        ("circles", circles),
    ] {
        let start = s.initial_state();
        // Whether each kind's vehicles are stored in id order.
        let stored = |sim: &mut Simulation| -> bool {
            let world = sim.world_mut();
            let mut query = world.query::<(&swarm_core::AgentId, &swarm_core::KindIndex)>();
            let mut last = std::collections::HashMap::new();
            query
                .iter(world)
                .all(|(id, kind)| last.insert(kind.0, id.0).is_none_or(|before| before < id.0))
        };
        let mut zorder = Simulation::new(s.config.clone(), start.clone());
        let empty = swarm_core::SimState {
            agents: Vec::new(),
            next_id: 0,
            ..start.clone()
        };
        let mut by_id = Simulation::new(s.config.clone(), empty);
        for a in &start.agents {
            assert_eq!(by_id.spawn(a.body, a.pose).unwrap(), a.id);
        }
        assert!(stored(&mut by_id), "{name}: spawned one by one in id order");
        assert!(
            !stored(&mut zorder),
            "{name}: the test needs storage out of id order"
        );
        for sim in [&mut zorder, &mut by_id] {
            sim.set_parallelism(Parallelism::Parallel);
            for _ in 0..40 {
                sim.tick();
            }
        }
        let (a, b) = (zorder.poses(), by_id.poses());
        let differ = a.iter().zip(&b).filter(|(p, q)| p != q).count();
        assert!(
            a.len() == b.len() && differ == 0,
            "{name}: {differ} of {} poses differ",
            a.len()
        );
        let (a, b) = (zorder.readings(), by_id.readings());
        let differ = a.iter().zip(&b).filter(|(p, q)| p != q).count();
        assert!(differ == 0, "{name}: {differ} vehicles' readings differ");
        assert_eq!(
            zorder.contact_counts(),
            by_id.contact_counts(),
            "{name}: contact counts"
        );
    }
}

/// Malformed obstacles and sensors, and vehicles placed in obstacles, exit 2 with the file,
/// the line and column of the value at fault, and its field path.
#[test]
fn bad_obstacles_and_placements_exit_2_naming_line_column_and_field() {
    let dir = TempDir::new("bodies");
    let cases = [
        (
            "obstacles: [Polygon(points: [(x: 0.0, y: 0.0), (x: 1.0, y: 1.0), (x: 0.5, y: 0.5)])]",
            "obstacles[0]: the polygon has zero area",
            "|Polygon",
        ),
        (
            "obstacles: [Polygon(points: [(x: 0.0, y: 0.0), (x: 2.0, y: 2.0), (x: 2.0, y: 0.0), (x: 0.0, y: 1.0)])]",
            "obstacles[0]: the polygon is not simple",
            "|Polygon",
        ),
        (
            "obstacles: [Circle(center: (x: 1.0, y: 1.0), radius: -0.5)]",
            "obstacles[0].radius: -0.5 must be positive",
            "radius: |-0.5",
        ),
        (
            "obstacles: [Segment(a: (x: 1.0, y: 1.0), b: (x: 1.0, y: 1.0))]",
            "obstacles[0]: a segment's two ends must differ",
            "|Segment",
        ),
        (
            "obstacles: [Box(min: (x: 1.0, y: 1.0), max: (x: 0.5, y: 2.0))]",
            "obstacles[0]: max must be greater than min",
            "|Box",
        ),
        (
            "obstacles: [Circle(center: (x: 1.0, y: 1.0), radius: 0.3)], vehicles: [(kind: \"2a\", pose: (x: 1.1, y: 1.0, theta: 0.0))]",
            "vehicles[0].pose: the vehicle's body would start inside obstacle 0",
            "pose: |(x: 1.1",
        ),
        (
            "obstacles: [Box(min: (x: -1.0, y: -1.0), max: (x: 3.0, y: 3.0))], vehicles: [(kind: \"2a\", count: 3, region: (min: (x: 0.5, y: 0.5), max: (x: 1.5, y: 1.5)))]",
            "vehicles[0]: vehicle 0 of the group (id 0) found no spot clear of the obstacles in 1000 draws",
            "[|(kind: \"2a\", count",
        ),
        (
            "vehicles: [(kind: \"2a\", pose: (x: 1.0, y: 1.0, theta: 0.0)), (kind: \"2a\", pose: (x: 1.05, y: 1.0, theta: 0.0))], contacts: (iterations: 4)",
            "vehicles[1].pose: the vehicle's body would start overlapping that of vehicle 0 (with contacts on, bodies start apart unless contacts.overlapping_start is true)",
            "pose: |(x: 1.05",
        ),
        (
            "vehicles: [(kind: \"2a\", count: 3, region: (min: (x: 1.0, y: 1.0), max: (x: 1.0, y: 1.0)))], contacts: (iterations: 4)",
            "vehicles[0]: the group's 3 bodies would cover 2.356 of its region, more than the 0.4 that random placement can keep apart",
            "[|(kind: \"2a\", count",
        ),
        (
            "vehicles: [(kind: \"2a\", count: 3, region: (min: (x: -1e308, y: 0.0), max: (x: 1e308, y: 1.0)))]",
            "vehicles[0].region: is too large: its width or height is not a finite number",
            "region: |(min",
        ),
        (
            "occlusion: true",
            "occlusion: shadows need obstacles to cast them",
            "occlusion: |true",
        ),
        (
            "contacts: (iterations: 0)",
            "contacts.iterations: 0 is not between 1 and 64",
            "iterations: |0",
        ),
        (
            "kinds: [(name: \"far\", sensors: [(position: (x: 0.05, y: 0.0), gain: 1.0, modality: Proximity(range: 5.0))], wiring: [[1.0, 1.0]])], vehicles: [(kind: \"far\", pose: (x: 1.0, y: 1.0, theta: 0.0))]",
            "kinds[0].sensors[0].modality.range: 5 is more than the world's larger side, 2",
            "range: |5.0",
        ),
        (
            "contacts: (iterations: 4, overlapping_start: 1)",
            "Expected boolean (at field `contacts.overlapping_start`)",
            "overlapping_start: |1",
        ),
        (
            "kinds: [(name: \"aimed\", sensors: [(position: (x: 0.05, y: 0.0), gain: 1.0, direction: 0.5)], wiring: [[1.0, 1.0]])], vehicles: [(kind: \"aimed\", pose: (x: 1.0, y: 1.0, theta: 0.0))]",
            "kinds[0].sensors[0].direction: a direction belongs to a proximity sensor",
            "direction: |0.5",
        ),
    ];
    for (i, (extra, want, anchor)) in cases.iter().enumerate() {
        let vehicles = if extra.contains("vehicles:") {
            String::new()
        } else {
            "vehicles: [(kind: \"2a\", pose: (x: 0.2, y: 0.2, theta: 0.0))],".to_string()
        };
        let text = format!("(steps: 5, seed: 1, {vehicles} {extra})");
        let path = dir.write(&format!("bad{i}.ron"), &text);
        let out = swarm([
            "run".as_ref(),
            path.as_os_str(),
            "--out".as_ref(),
            dir.join(&format!("out{i}")).as_os_str(),
        ]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{text}: {err}");
        // The column of the value the error is about: where `|` stands in the anchor.
        let (before, after) = anchor.split_once('|').unwrap();
        let col = text.find(&format!("{before}{after}")).unwrap() + before.len() + 1;
        let want = format!("{}:1:{col}: {want}", path.display());
        assert!(err.contains(&want), "{text}:\n{err}\nwants {want}");
        assert!(
            !dir.join(&format!("out{i}")).exists(),
            "{text}: wrote output"
        );
    }
    // With `overlapping_start`, bodies may start on top of each other.
    for (i, (extra, _, _)) in cases[7..9].iter().enumerate() {
        let extra = extra.replace(
            "contacts: (iterations: 4)",
            "contacts: (iterations: 4, overlapping_start: true)",
        );
        let path = dir.write(
            &format!("packed{i}.ron"),
            format!("(steps: 5, seed: 1, {extra})"),
        );
        swarm_ok(["validate".as_ref(), path.as_os_str()]);
    }
    // A value that an override set is not in the file, so its error names no line.
    let path = dir.write("good.ron", "(steps: 5, seed: 1, vehicles: [(kind: \"2a\", pose: (x: 0.2, y: 0.2, theta: 0.0))],\n obstacles: [Circle(center: (x: 1.0, y: 1.0), radius: 0.3)])");
    let out = swarm([
        "validate".as_ref(),
        path.as_os_str(),
        "--set".as_ref(),
        "obstacles[0].radius=-2".as_ref(),
    ]);
    let want = format!(
        "{}: obstacles[0].radius: -2 must be positive",
        path.display()
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains(&want), "{}", stderr(&out));
}

/// Frames draw obstacles in grey under the vehicles: the centre of a box and of a disc are
/// the obstacle grey, the open floor is not.
#[test]
fn frames_draw_the_obstacles() {
    let dir = TempDir::new("bodies-frames");
    let path = dir.write(
        "walls.ron",
        "(steps: 1, seed: 1, world: (min: (x: 0.0, y: 0.0), max: (x: 2.0, y: 2.0), boundary: Walls),
          obstacles: [Box(min: (x: 0.2, y: 0.2), max: (x: 0.8, y: 0.8)), Circle(center: (x: 1.5, y: 1.5), radius: 0.3)],
          vehicles: [(kind: \"avoider\", pose: (x: 1.5, y: 0.5, theta: 0.0))],
          render: (width: 200, height: 200, decorations: false))",
    );
    let out = dir.join("out");
    swarm_ok([
        "run".as_ref(),
        path.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "-q".as_ref(),
    ]);
    let frame = image::open(out.join("frames/frame_000001.png"))
        .unwrap()
        .to_rgb8();
    let grey = [150, 150, 150];
    // World (0.5, 0.5) and (1.5, 1.5) in a 200-pixel frame of the 2 × 2 world, y up.
    assert_eq!(frame.get_pixel(50, 150).0, grey, "the box");
    assert_eq!(frame.get_pixel(150, 50).0, grey, "the disc");
    assert_ne!(frame.get_pixel(50, 50).0, grey, "the floor");
}

/// With `render: (rays: true)` each proximity ray is drawn from its sensor to what it senses:
/// an avoider facing a box a little nearer than its range has rays that stop at the box's
/// face, and with the box out of reach the same rays run on past where the face was. Without
/// `rays`, no ray is drawn.
#[test]
fn frames_draw_proximity_rays_to_what_they_sense() {
    let dir = TempDir::new("bodies-rays");
    // The box's face is at x = `face`; the front sensors sit at x ≈ 0.948 and see 0.1 ahead.
    let frame = |face: f64, rays: bool| {
        let path = dir.write(
            "rays.ron",
            format!(
                "(steps: 1, seed: 1, world: (min: (x: 0.0, y: 0.0), max: (x: 2.0, y: 2.0), boundary: Walls),
                  obstacles: [Box(min: (x: {face}, y: 0.5), max: (x: 1.8, y: 1.5))],
                  vehicles: [(kind: \"avoider\", pose: (x: 0.9, y: 1.0, theta: 0.0))],
                  render: (width: 200, height: 200, decorations: false, trails: false, rays: {rays}))"
            ),
        );
        let out = dir.join("out");
        swarm_ok([
            "run".as_ref(),
            path.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
            "--force".as_ref(),
            "-q".as_ref(),
        ]);
        image::open(out.join("frames/frame_000000.png"))
            .unwrap()
            .to_rgb8()
    };
    let orange = |p: &image::Rgb<u8>| {
        let [r, g, b] = p.0.map(i32::from);
        r > 150 && r - b > 60 && r - g > 30 && g - b > 30
    };
    // Orange pixels whose column is at least `x` (100 pixels per world unit).
    let right_of = |img: &image::RgbImage, x: u32| {
        img.enumerate_pixels()
            .filter(|&(i, _, p)| i >= x && orange(p))
            .count()
    };
    let near = frame(1.0, true);
    let far = frame(1.3, true);
    let off = frame(1.0, false);
    assert!(
        right_of(&near, 90) > 10,
        "the rays are drawn up to the face"
    );
    assert_eq!(right_of(&near, 103), 0, "no ray goes into the box");
    assert!(
        right_of(&far, 103) > 3,
        "out of reach, the rays run past x = 1"
    );
    assert_eq!(right_of(&far, 106), 0, "a ray ends at its range");
    assert_eq!(right_of(&off, 0), 0, "no rays unless asked for");
}

/// `run.json` sums the contacts of every step, and a run killed after a checkpoint and
/// resumed sums the same as one that ran through.
#[test]
fn run_json_counts_contacts_through_a_resume() {
    let dir = TempDir::new("bodies-contacts");
    let args = |out: &std::path::Path, extra: &[&str]| {
        let mut a: Vec<String> = [
            "run",
            crate::util::scenario("arena.ron").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--steps",
            "12000",
            "--record-every",
            "1000",
            "-q",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let whole = dir.join("whole");
    swarm_ok(args(&whole, &[]));
    let read = |out: &std::path::Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap()
    };
    let totals = read(&whole)["contacts"].clone();

    // The same sums from the library, over the first 300 steps, against a short run.
    let s = load_scenario("arena");
    let mut sim = Simulation::new(s.config.clone(), s.initial_state());
    let (mut pairs, mut obstacle) = (0, 0);
    for _ in 0..300 {
        sim.tick();
        pairs += sim.contact_counts().vehicle_pairs;
        obstacle += sim.contact_counts().obstacle;
    }
    let short = dir.join("short");
    let mut short_args = args(&short, &[]);
    short_args[5] = "300".to_string();
    swarm_ok(short_args);
    assert_eq!(read(&short)["contacts"]["vehicle_pairs"], pairs);
    assert_eq!(read(&short)["contacts"]["obstacle"], obstacle);
    assert!(pairs > 0, "no vehicle contacts in 300 steps of the arena");

    let cut = dir.join("cut");
    let mut child = crate::util::spawn(args(&cut, &["--checkpoint-every", "1000"]));
    let checkpoint = cut.join("checkpoint.bin");
    crate::util::wait_until("a checkpoint", || checkpoint.exists());
    crate::util::kill(&child, "-KILL");
    let _ = child.wait();
    assert_eq!(
        read(&cut)["status"],
        "running",
        "the run ended before it was killed"
    );
    swarm_ok(["resume", cut.to_str().unwrap(), "-q"]);
    assert_eq!(read(&cut)["status"], "complete");
    assert_eq!(read(&cut)["contacts"], totals, "resumed sums differ");
    eprintln!("arena, 12,000 steps: contacts {totals}");
}
