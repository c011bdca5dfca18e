//! Frames on disk: PNG files drawn and encoded on a thread pool while the simulation runs,
//! `frames.json`, and the optional GIF and MP4, assembled from the PNG files in order once
//! the run is complete (so that a resumed run makes exactly the same animation).

use std::collections::BTreeMap;
use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use swarm_core::{AgentBody, MAX_SENSORS, Pose, SimConfig};
use swarm_render::{Canvas, FrameJob, RenderSettings, Renderer, Style, encode_png};
use swarm_scenario::{RenderStyle, Scenario};

use crate::cli::RunArgs;
use crate::signals::StopSignal;
use swarm_study::{RunDir, write_atomic};

/// Frames per second written into animations.
const ANIMATION_FPS: u32 = 20;

/// Where and how frames are written, resolved from the scenario and the flags.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FramePlan {
    /// The frames directory.
    pub dir: PathBuf,
    /// A frame every this many steps.
    pub every: u64,
    /// What frames show.
    pub settings: RenderSettings,
    /// The animated GIF to write, if any.
    pub gif: Option<PathBuf>,
    /// The MP4 to write, if any.
    pub mp4: Option<PathBuf>,
}

/// Resolves the frame plan: frames are written when asked for by a flag, or by default when
/// the scenario has a `render` section, unless `--no-frames` is given.
pub fn plan(args: &RunArgs, scenario: &Scenario, out_dir: &Path) -> Result<Option<FramePlan>> {
    let wanted = args.frames.is_some() || args.gif.is_some() || args.mp4.is_some();
    if args.no_frames || (!wanted && scenario.raw.render.is_none()) {
        return Ok(None);
    }
    let render = scenario.render();
    let (width, height) = args
        .size
        .unwrap_or((render.width.unwrap_or(640), render.height.unwrap_or(480)));
    let n_agents = scenario.n_agents as usize;
    let style = match render.style.unwrap_or(RenderStyle::Auto) {
        RenderStyle::Auto => Style::auto(n_agents),
        RenderStyle::Full => Style::Full,
        RenderStyle::Glyph => Style::Glyph,
        RenderStyle::Density => Style::Density,
    };
    let title = args
        .scenario
        .file_stem()
        .map_or_else(|| "swarm".to_string(), |s| s.to_string_lossy().into_owned());
    for (flag, path) in [("--gif", &args.gif), ("--mp4", &args.mp4)] {
        if let Some(path) = path {
            check_file_target(flag, path, out_dir)?;
        }
    }
    if args.mp4.is_some() {
        check_ffmpeg()?;
    }
    let dir = args
        .frames
        .clone()
        .unwrap_or_else(|| out_dir.join(RunDir::FRAMES));
    let absolute = |p: &Path| {
        std::path::absolute(p).with_context(|| format!("cannot resolve {}", p.display()))
    };
    Ok(Some(FramePlan {
        dir: absolute(&dir)?,
        every: args.frame_every.or(render.frame_every).unwrap_or(1),
        settings: RenderSettings {
            width,
            height,
            heatmap: render.heatmap.unwrap_or(false),
            trails: render.trails.unwrap_or(true),
            decorations: render.decorations.unwrap_or(false),
            style,
            title,
            rays: render.rays.unwrap_or(false),
        },
        gif: args.gif.as_deref().map(absolute).transpose()?,
        mp4: args.mp4.as_deref().map(absolute).transpose()?,
    }))
}

/// Checks that the directory of an animation exists (or is the output directory, which the
/// run creates); whether the file itself may be written is `guard::check_file_output`'s.
fn check_file_target(flag: &str, path: &Path, out_dir: &Path) -> Result<()> {
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    // The output directory is created by the run itself.
    let in_out_dir = std::path::absolute(parent).is_ok_and(|p| p == out_dir);
    if !parent.is_dir() && !in_out_dir {
        bail!(
            "{flag} {}: directory {} does not exist",
            path.display(),
            parent.display()
        );
    }
    Ok(())
}

/// Fails with a clear message when ffmpeg cannot be started.
pub fn check_ffmpeg() -> Result<()> {
    let found = Command::new("ffmpeg")
        .arg("-version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !found {
        bail!(
            "--mp4 needs ffmpeg, which was not found on PATH; install it (for example `apt-get install ffmpeg`) or use --gif instead"
        );
    }
    Ok(())
}

/// One entry of `frames.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameEntry {
    file: String,
    step: u64,
}

/// `frames.json`.
#[derive(Serialize)]
struct FrameIndex<'a> {
    width: u32,
    height: u32,
    world_to_pixel: [f64; 6],
    frames: &'a [FrameEntry],
}

/// A finished frame, back from the pool.
struct Done {
    index: usize,
    step: u64,
}

/// What a checkpoint keeps of the frames: the list so far and the trail layer.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FramesCheckpoint {
    /// The frames written, in order.
    pub listed: Vec<FrameEntry>,
    /// The trail layer's coverage bytes (empty without trails).
    pub trails: Vec<u8>,
}

/// Writes `bytes` under a temporary name and renames it into place. Unlike `write_atomic`
/// it does not sync: frames are many and an interrupted process (not a power cut) is what
/// must never leave a truncated PNG.
fn write_renamed(path: &Path, bytes: &[u8]) -> Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp"));
    let res = swarm_study::disk::fresh_file(&tmp)
        .and_then(|mut f| f.write_all(bytes))
        .and_then(|()| fs::rename(&tmp, path));
    if let Err(e) = res {
        let _ = fs::remove_file(&tmp);
        return Err(e).with_context(|| format!("cannot write {}", path.display()));
    }
    Ok(())
}

/// Draws, encodes and writes frames while the simulation runs.
/// The sensors' readings of every agent, a row per pose.
pub type Readings = Vec<[f64; MAX_SENSORS]>;

pub struct FrameWriter {
    dir: PathBuf,
    every: u64,
    renderer: Renderer,
    pool: rayon::ThreadPool,
    tx: mpsc::Sender<Result<Done>>,
    rx: mpsc::Receiver<Result<Done>>,
    in_flight: usize,
    max_in_flight: usize,
    submitted: usize,
    pending: BTreeMap<usize, Done>,
    listed: Vec<FrameEntry>,
    last_index_write: Instant,
    size: (u32, u32),
}

impl FrameWriter {
    /// Prepares the renderer and submits frame 0 (with `start_readings`, the readings in the
    /// starting state, for rays), or, when resuming, restores the frame list
    /// and trail layer of a checkpoint instead.
    pub fn start(
        plan: &FramePlan,
        config: &SimConfig,
        bodies: &[AgentBody],
        start: &[Pose],
        threads: usize,
        resume: Option<&FramesCheckpoint>,
        start_readings: Option<Readings>,
    ) -> Result<Self> {
        fs::create_dir_all(&plan.dir)
            .with_context(|| format!("cannot create frames directory {}", plan.dir.display()))?;
        let mut renderer = Renderer::new(&plan.settings, config, bodies, start);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .thread_name(|i| format!("swarm-frames-{i}"))
            .build()
            .context("cannot start the frame threads")?;
        let (tx, rx) = mpsc::channel();
        let (w, h) = (plan.settings.width, plan.settings.height);
        // Frames in flight are bounded by count and by memory (about 256 MiB of pixels).
        let frame_bytes = (w as usize * h as usize * 4).max(1);
        let max_in_flight = (2 * threads.max(1) + 2)
            .min((256 << 20) / frame_bytes)
            .max(1);
        if let Some(saved) = resume
            && !saved.trails.is_empty()
            && !renderer.restore_trails(&saved.trails)
        {
            bail!("the checkpoint's trail layer does not match the frame size {w}x{h}");
        }
        let mut writer = FrameWriter {
            dir: plan.dir.clone(),
            every: plan.every,
            renderer,
            pool,
            tx,
            rx,
            in_flight: 0,
            max_in_flight,
            submitted: 0,
            pending: BTreeMap::new(),
            listed: Vec::new(),
            last_index_write: Instant::now(),
            size: (w, h),
        };
        match resume {
            Some(saved) => {
                // A frame listed but gone would leave a hole in the animation.
                if let Some(gone) = saved
                    .listed
                    .iter()
                    .find(|f| !plan.dir.join(&f.file).is_file())
                {
                    bail!(
                        "frame {} (step {}) was written before the checkpoint but is no longer in {}; the run cannot be resumed without it (start it again with --force)",
                        gone.file,
                        gone.step,
                        plan.dir.display()
                    );
                }
                writer.listed = saved.listed.clone();
                writer.submitted = saved.listed.len();
            }
            None => writer.submit(0, start.to_vec(), start_readings)?,
        }
        writer.write_index()?;
        Ok(writer)
    }

    /// Whether the frame after `step` is drawn and wants the sensors' readings, for rays.
    pub fn wants_readings(&self, step: u64, last: bool) -> bool {
        self.renderer.draws_rays() && (step.is_multiple_of(self.every) || last)
    }

    /// Feeds the poses after `step`, and the readings in that state when
    /// [`FrameWriter::wants_readings`] asks for them; a frame is drawn every `every` steps
    /// and at the last.
    pub fn after_step(
        &mut self,
        step: u64,
        last: bool,
        poses: &[Pose],
        readings: Option<Readings>,
    ) -> Result<()> {
        self.renderer.add_trail(poses);
        if step.is_multiple_of(self.every) || last {
            self.submit(step, poses.to_vec(), readings)?;
        }
        Ok(())
    }

    fn submit(&mut self, step: u64, poses: Vec<Pose>, readings: Option<Readings>) -> Result<()> {
        while self.in_flight >= self.max_in_flight {
            self.receive(true)?;
        }
        let mut job = self.renderer.frame(step, poses);
        if let Some(readings) = readings {
            job = job.with_readings(readings);
        }
        let index = self.submitted;
        let path = self.dir.join(RunDir::frame_name(index));
        let tx = self.tx.clone();
        self.pool.spawn(move || {
            let _ = tx.send(draw(job, index, &path));
        });
        self.submitted += 1;
        self.in_flight += 1;
        self.receive(false)
    }

    /// Collects finished frames; blocks for one when `wait` is set.
    fn receive(&mut self, wait: bool) -> Result<()> {
        loop {
            let msg = if wait {
                match self.rx.recv() {
                    Ok(m) => m,
                    Err(_) => bail!("the frame threads stopped unexpectedly"),
                }
            } else {
                match self.rx.try_recv() {
                    Ok(m) => m,
                    Err(_) => break,
                }
            };
            self.in_flight -= 1;
            let done = msg?;
            self.pending.insert(done.index, done);
            self.flush_in_order()?;
            if wait {
                break;
            }
        }
        if self.last_index_write.elapsed() > Duration::from_millis(500) {
            self.write_index()?;
        }
        Ok(())
    }

    fn flush_in_order(&mut self) -> Result<()> {
        while let Some(done) = self.pending.remove(&self.listed.len()) {
            self.listed.push(FrameEntry {
                file: RunDir::frame_name(done.index),
                step: done.step,
            });
        }
        Ok(())
    }

    /// Waits for every frame in flight and rewrites `frames.json`; returns what a checkpoint
    /// needs to continue the frames exactly.
    pub fn sync(&mut self) -> Result<FramesCheckpoint> {
        while self.in_flight > 0 {
            self.receive(true)?;
        }
        self.write_index()?;
        Ok(FramesCheckpoint {
            listed: self.listed.clone(),
            trails: self
                .renderer
                .trail_bytes()
                .map(<[u8]>::to_vec)
                .unwrap_or_default(),
        })
    }

    fn write_index(&mut self) -> Result<()> {
        let index = FrameIndex {
            width: self.size.0,
            height: self.size.1,
            world_to_pixel: self.renderer.viewport().world_to_pixel(),
            frames: &self.listed,
        };
        let mut text = serde_json::to_string_pretty(&index).context("cannot encode frames.json")?;
        text.push('\n');
        write_atomic(&self.dir.join(RunDir::FRAMES_INDEX), text.as_bytes())?;
        self.last_index_write = Instant::now();
        Ok(())
    }

    /// Waits for every frame and writes `frames.json`. Returns the frames written.
    pub fn finish(mut self) -> Result<Vec<FrameEntry>> {
        self.sync()?;
        Ok(self.listed)
    }
}

/// Draws, encodes and writes one frame (runs on the pool).
fn draw(job: FrameJob, index: usize, path: &Path) -> Result<Done> {
    let canvas: Canvas = job.render();
    let png = encode_png(&canvas).context("cannot encode a frame")?;
    write_renamed(path, &png)?;
    Ok(Done {
        index,
        step: job.step(),
    })
}

fn tmp_beside(path: &Path, suffix: &str) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp{suffix}"))
}

/// Decodes frames `listed` of `dir` in order, a chunk at a time in parallel, and hands
/// each to `sink`.
fn each_frame(
    dir: &Path,
    listed: &[FrameEntry],
    stop: &StopSignal,
    mut sink: impl FnMut(image::RgbImage) -> Result<()>,
) -> Result<()> {
    for chunk in listed.chunks(16) {
        stop.check()?;
        let images: Vec<Result<image::RgbImage>> = chunk
            .par_iter()
            .map(|f| {
                let path = dir.join(&f.file);
                Ok(image::open(&path)
                    .with_context(|| format!("cannot read frame {}", path.display()))?
                    .to_rgb8())
            })
            .collect();
        for img in images {
            sink(img?)?;
        }
    }
    Ok(())
}

/// Writes the GIF and MP4 of `plan` from the frames on disk, decoding and quantising on a
/// pool of `threads` threads (the run's size, as for every other parallel stage). A signal
/// stops it between frames with [`crate::signals::Stopped`], leaving no partial file.
pub fn make_animations(
    plan: &FramePlan,
    listed: &[FrameEntry],
    stop: &StopSignal,
    threads: usize,
) -> Result<()> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .thread_name(|i| format!("swarm-animation-{i}"))
        .build()
        .context("cannot start the animation threads")?;
    pool.install(|| assemble(plan, listed, stop))
}

fn assemble(plan: &FramePlan, listed: &[FrameEntry], stop: &StopSignal) -> Result<()> {
    let (w, h) = (plan.settings.width, plan.settings.height);
    if let Some(path) = &plan.gif {
        let (Ok(w16), Ok(h16)) = (u16::try_from(w), u16::try_from(h)) else {
            bail!("a GIF is at most 65535 pixels on a side, not {w}x{h}");
        };
        let tmp = tmp_beside(path, "");
        let res = (|| -> Result<()> {
            let file = swarm_study::disk::fresh_file(&tmp)
                .with_context(|| format!("cannot create {}", tmp.display()))?;
            let mut encoder = gif::Encoder::new(BufWriter::new(file), w16, h16, &[])?;
            encoder.set_repeat(gif::Repeat::Infinite)?;
            for chunk in listed.chunks(16) {
                stop.check()?;
                // Quantising is the slow part, so it runs in parallel; frames go out in order.
                let frames: Vec<Result<gif::Frame<'static>>> = chunk
                    .par_iter()
                    .map(|f| {
                        let p = plan.dir.join(&f.file);
                        let img = image::open(&p)
                            .with_context(|| format!("cannot read frame {}", p.display()))?
                            .to_rgb8();
                        let mut frame = gif::Frame::from_rgb_speed(w16, h16, img.as_raw(), 10);
                        frame.delay = (100 / ANIMATION_FPS) as u16;
                        Ok(frame)
                    })
                    .collect();
                for frame in frames {
                    encoder.write_frame(&frame?)?;
                }
            }
            let mut file = encoder.into_inner()?;
            file.flush()?;
            file.get_ref().sync_all()?;
            fs::rename(&tmp, path)?;
            Ok(())
        })();
        if let Err(e) = res {
            let _ = fs::remove_file(&tmp);
            return Err(e).with_context(|| format!("cannot write {}", path.display()));
        }
    }
    if let Some(path) = &plan.mp4 {
        check_ffmpeg()?;
        let tmp = tmp_beside(path, ".mp4");
        // ffmpeg opens the name itself, so nothing may be there for it to write through.
        swarm_study::disk::remove_stale(&tmp)
            .with_context(|| format!("cannot remove {}", tmp.display()))?;
        let mut child = Command::new("ffmpeg")
            .args([
                "-y",
                "-loglevel",
                "error",
                "-f",
                "rawvideo",
                "-pix_fmt",
                "rgb24",
            ])
            .args([
                "-s",
                &format!("{w}x{h}"),
                "-r",
                &ANIMATION_FPS.to_string(),
                "-i",
                "-",
            ])
            .args([
                "-vf",
                "pad=ceil(iw/2)*2:ceil(ih/2)*2",
                "-pix_fmt",
                "yuv420p",
                "-f",
                "mp4",
            ])
            .arg(&tmp)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::inherit())
            .spawn()
            .context("cannot start ffmpeg")?;
        let piped = match child.stdin.take() {
            Some(mut stdin) => each_frame(&plan.dir, listed, stop, |img| {
                stdin
                    .write_all(img.as_raw())
                    .context("ffmpeg stopped accepting frames")
            }),
            None => Err(anyhow::anyhow!("cannot write to ffmpeg")),
        };
        let status = child.wait().context("cannot wait for ffmpeg")?;
        if piped.is_err() || !status.success() {
            let _ = fs::remove_file(&tmp);
            // ffmpeg shares the terminal's Ctrl-C, so a failure then is the signal's.
            stop.check()?;
            piped?;
            bail!("ffmpeg failed ({status}) writing {}", path.display());
        }
        fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}
