//! Frames, animations and plots: the picture is where the trajectory says, and it stays the
//! same from build to build.

use std::fs;
use std::path::Path;

use crate::util::{TempDir, read_trajectory, scenario, stderr, swarm, swarm_ok};

fn frames_json(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&fs::read_to_string(dir.join("frames.json")).unwrap()).unwrap()
}

fn decode(path: &Path) -> image::RgbImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8()
}

fn sha256(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[test]
fn frames_follow_the_trajectory_and_frames_json_maps_it() {
    let dir = TempDir::new("frames");
    let out = dir.join("out");
    let frames = out.join("frames");
    swarm_ok([
        "run",
        scenario("seed_2b.ron").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--frames",
        frames.to_str().unwrap(),
        "--frame-every",
        "7",
        "-q",
    ]);
    let index = frames_json(&frames);
    let (w, h) = (
        index["width"].as_u64().unwrap(),
        index["height"].as_u64().unwrap(),
    );
    assert_eq!((w, h), (640, 480));
    let m: Vec<f64> = index["world_to_pixel"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(m[4] < 0.0, "y must point down in the image");
    let listed = index["frames"].as_array().unwrap();
    // Steps 0, 7, …, 98 and the last step, 100.
    let steps: Vec<u64> = listed.iter().map(|f| f["step"].as_u64().unwrap()).collect();
    let mut expected: Vec<u64> = (0..=100).step_by(7).collect();
    expected.push(100);
    assert_eq!(steps, expected);
    for (k, f) in listed.iter().enumerate() {
        assert_eq!(f["file"], format!("frame_{k:06}.png"));
    }

    // The body is filled with the kind's tint; its centroid is the mapped pose.
    let tint = swarm_render::kind_color(0)
        .mix(swarm_render::Rgb([255, 255, 255]), 0.7)
        .0;
    let rows = read_trajectory(&out.join("trajectory.csv"));
    for f in listed.iter().step_by(3) {
        let step = f["step"].as_u64().unwrap();
        let row = rows.iter().find(|r| r.step == step && r.id == 0).unwrap();
        let (px, py) = (
            m[0] * row.x + m[1] * row.y + m[2],
            m[3] * row.x + m[4] * row.y + m[5],
        );
        let img = decode(&frames.join(f["file"].as_str().unwrap()));
        assert_eq!(img.dimensions(), (640, 480));
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
        for (i, j, p) in img.enumerate_pixels() {
            let (ci, cj) = (f64::from(i) + 0.5, f64::from(j) + 0.5);
            if p.0 == tint && (ci - px).abs() < 40.0 && (cj - py).abs() < 40.0 {
                sx += ci;
                sy += cj;
                n += 1.0;
            }
        }
        assert!(
            n > 100.0,
            "step {step}: only {n} body pixels near ({px}, {py})"
        );
        let (cx, cy) = (sx / n, sy / n);
        assert!(
            (cx - px).abs() < 0.75 && (cy - py).abs() < 0.75,
            "step {step}: body centroid ({cx:.2}, {cy:.2}) but the pose maps to ({px:.2}, {py:.2})"
        );
        // The sensors are drawn in pure red, and only the sensors are.
        let red = img.pixels().filter(|p| p.0 == [255, 0, 0]).count();
        assert!(red > 0, "step {step}: no sensor pixels");
    }
}

/// Renders `name` at 64×64 for a few steps and hashes the decoded pixels of every frame.
fn golden(name: &str, steps: &str, every: &str) -> Vec<String> {
    let dir = TempDir::new("golden");
    let out = dir.join("out");
    swarm_ok([
        "run",
        scenario(name).to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--size",
        "64x64",
        "--steps",
        steps,
        "--frame-every",
        every,
        "-q",
    ]);
    let index = frames_json(&out.join("frames"));
    index["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| sha256(decode(&out.join("frames").join(f["file"].as_str().unwrap())).as_raw()))
        .collect()
}

#[test]
fn small_frames_match_their_golden_checksums() {
    // Regenerate by running this test and copying the printed hashes, after checking the
    // frames by eye: a change here is a change in what users see.
    let cases = [
        ("seed_2b.ron", "20", "10"),
        ("swarm_1k.ron", "4", "2"),
        ("swarm_100k.ron", "2", "2"),
    ];
    let expected: [&[&str]; 3] = [GOLDEN_SEED_2B, GOLDEN_SWARM_1K, GOLDEN_SWARM_100K];
    let got: Vec<Vec<String>> = cases
        .iter()
        .map(|(name, steps, every)| golden(name, steps, every))
        .collect();
    for ((name, _, _), hashes) in cases.iter().zip(&got) {
        println!("{name}: {hashes:#?}");
    }
    for (((name, _, _), hashes), want) in cases.iter().zip(&got).zip(expected) {
        assert_eq!(hashes, want, "{name}: frames changed");
    }
}

const GOLDEN_SEED_2B: &[&str] = &[
    "fb5a2c670fe9b8c53e85691209ec7083bf7c79e659861c37e6fa296fc7a0102b",
    "075ab71f2e3180a0d50cca78fe3546cb73243fc36e8d9d012b82376678c11092",
    "cc8c685fccf29e9fc73e5ba32eae589a7fd5c19ca64573a72a664643d630ffe8",
];
const GOLDEN_SWARM_1K: &[&str] = &[
    "efd9b0495d031ad07f728e0fc53195af0b84c58676cc936c4f22f48d2d09cf64",
    "2f817d30861aa44e7d47bb0592236ced85c08bfd303cb028d75fee80acc01f46",
    "5f2dab1c474d990c07986e4480efcae321ab6e5c49fa23da7e7dd11ab9e58642",
];
const GOLDEN_SWARM_100K: &[&str] = &[
    "9470d10a7ef06d9e347920848f25c41beaa233ca5f8fbe5557bf6739a5d97b90",
    "e4df942f6574be3b51909ef704308f63e758be916813fac01d5ca2657e038be0",
];

#[test]
fn gif_holds_every_frame() {
    let dir = TempDir::new("gif");
    let out = dir.join("out");
    let gif_path = dir.join("seed.gif");
    swarm_ok([
        "run",
        scenario("seed_2a.ron").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--size",
        "160x120",
        "--frame-every",
        "10",
        "--gif",
        gif_path.to_str().unwrap(),
        "-q",
    ]);
    let listed = frames_json(&out.join("frames"))["frames"]
        .as_array()
        .unwrap()
        .len();
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options
        .read_info(fs::File::open(&gif_path).unwrap())
        .unwrap();
    assert_eq!((decoder.width(), decoder.height()), (160, 120));
    let mut n = 0;
    while decoder.read_next_frame().unwrap().is_some() {
        n += 1;
    }
    assert_eq!(n, listed);
    assert_eq!(n, 11);
}

fn ffmpeg_available() -> bool {
    std::process::Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success())
}

#[test]
fn mp4_is_written_when_ffmpeg_exists_and_explained_when_not() {
    let dir = TempDir::new("mp4");
    let mp4 = dir.join("seed.mp4");
    let args = |out: &str| {
        vec![
            "run".to_string(),
            scenario("seed_2b.ron").to_str().unwrap().to_string(),
            "--out".to_string(),
            dir.join(out).to_str().unwrap().to_string(),
            "--size".to_string(),
            "161x121".to_string(),
            "--mp4".to_string(),
            mp4.to_str().unwrap().to_string(),
            "-q".to_string(),
        ]
    };
    // Without ffmpeg on PATH: a clear message, exit 2, and nothing written.
    let empty = dir.join("empty-path");
    fs::create_dir_all(&empty).unwrap();
    let res = std::process::Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args(args("without"))
        .env("PATH", &empty)
        .output()
        .unwrap();
    assert_eq!(res.status.code(), Some(2), "{}", stderr(&res));
    assert!(stderr(&res).contains("ffmpeg"), "{}", stderr(&res));
    assert!(!dir.join("without").join("trajectory.csv").exists());
    assert!(!mp4.exists());

    // .ci/run installs ffmpeg; on a machine without it only the refusal above is checked.
    if !ffmpeg_available() {
        eprintln!("ffmpeg is not installed: skipping the encoding half of this test");
        return;
    }
    swarm_ok(args("with"));
    let probe = std::process::Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
        .args([
            "-show_entries",
            "stream=nb_read_frames,width,height",
            "-of",
            "csv=p=0",
        ])
        .arg(&mp4)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&probe.stdout);
    assert_eq!(text.trim(), "162,122,101", "ffprobe says {text:?}");
}

#[test]
fn plot_writes_a_picture_of_the_run() {
    let dir = TempDir::new("plot");
    let out = dir.join("out");
    swarm_ok([
        "run",
        scenario("seed_2b.ron").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-frames",
        "-q",
    ]);
    swarm_ok(["plot", out.to_str().unwrap(), "-q"]);
    let img = decode(&out.join("plot.png"));
    assert_eq!(img.dimensions(), (1200, 700));
    let colours: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(
        colours.len() > 50,
        "a plot with {} colours is blank",
        colours.len()
    );
    // The path's colour (kind 0) is drawn.
    assert!(colours.contains(&swarm_render::kind_color(0).0));

    let other = dir.join("custom.png");
    swarm_ok([
        "plot",
        out.to_str().unwrap(),
        "-o",
        other.to_str().unwrap(),
        "--size",
        "800x500",
        "-q",
    ]);
    assert_eq!(decode(&other).dimensions(), (800, 500));

    // Not a run directory, or a damaged trajectory: exit 2 with a message.
    let res = swarm(["plot", dir.path().to_str().unwrap()]);
    assert_eq!(res.status.code(), Some(2));
    assert!(
        stderr(&res).contains("not a run directory"),
        "{}",
        stderr(&res)
    );
    fs::write(
        out.join("trajectory.csv"),
        "step,id,x,y,theta\n0,0,zero,1,2\n",
    )
    .unwrap();
    let res = swarm(["plot", out.to_str().unwrap()]);
    assert_eq!(res.status.code(), Some(2));
    assert!(
        stderr(&res).contains("trajectory.csv:2"),
        "{}",
        stderr(&res)
    );
}

#[test]
fn a_frames_directory_with_results_is_refused_before_anything_is_written() {
    let dir = TempDir::new("framesdir");
    let frames = dir.join("frames");
    fs::create_dir_all(&frames).unwrap();
    fs::write(frames.join("frame_000000.png"), b"old").unwrap();
    let out = dir.join("out");
    let args = |force: bool| {
        let mut a = vec![
            "run".to_string(),
            scenario("seed_2a.ron").to_str().unwrap().to_string(),
            "--out".to_string(),
            out.to_str().unwrap().to_string(),
            "--frames".to_string(),
            frames.to_str().unwrap().to_string(),
            "--size".to_string(),
            "64x48".to_string(),
            "-q".to_string(),
        ];
        if force {
            a.push("--force".to_string());
        }
        a
    };
    let res = swarm(args(false));
    assert_eq!(res.status.code(), Some(2));
    assert!(
        stderr(&res).contains("frames directory") && stderr(&res).contains("--force"),
        "{}",
        stderr(&res)
    );
    assert!(
        !out.exists(),
        "the output directory was created although the run was refused"
    );
    assert_eq!(fs::read(frames.join("frame_000000.png")).unwrap(), b"old");

    swarm_ok(args(true));
    let n = fs::read_dir(&frames).unwrap().count();
    assert_eq!(n, 102, "101 frames and frames.json");
    decode(&frames.join("frame_000000.png"));
}

#[test]
fn unwritable_frame_targets_and_bad_sizes_exit_2() {
    let dir = TempDir::new("unwritable");
    let file = dir.write("plain-file", "x");
    let bad_frames = file.join("frames");
    for extra in [
        vec!["--frames", bad_frames.to_str().unwrap()],
        vec![
            "--gif",
            dir.join("missing-dir").join("a.gif").to_str().unwrap(),
        ],
        vec!["--size", "0x10"],
        vec!["--size", "wide"],
        vec!["--size", "100000x10"],
        vec!["--frame-every", "0"],
    ] {
        let seed = scenario("seed_2a.ron");
        let mut args = vec!["run", seed.to_str().unwrap()];
        let out = dir.join("out");
        args.extend(["--out", out.to_str().unwrap()]);
        args.extend(extra.iter().copied());
        let res = swarm(&args);
        assert_eq!(res.status.code(), Some(2), "{extra:?}: {}", stderr(&res));
        assert!(!stderr(&res).contains("panicked"), "{}", stderr(&res));
        let _ = fs::remove_dir_all(&out);
    }
}
