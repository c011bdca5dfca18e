//! `swarm serve`: the live view in a browser. One thread runs the simulation (or the replay)
//! and publishes each frame; an axum server on tokio serves the page and a WebSocket per
//! browser that carries the frames out and the page's commands in.

use std::net::SocketAddr;
use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use axum::extract::State;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use futures_util::{SinkExt, StreamExt};
use tokio::sync::{mpsc, oneshot, watch};

use crate::cli::{ServeArgs, Verbosity};
use crate::live::{Command, Live, Replay, Reply, View};

/// The page, with its script and style inline: nothing is fetched from elsewhere.
const PAGE: &str = include_str!("serve_page.html");

/// The longest command a page may send; longer ones get an error frame.
pub const MAX_COMMAND_BYTES: usize = 4096;

/// The longest message the WebSocket reads at all; a longer one closes that connection.
const MAX_MESSAGE_BYTES: usize = 1 << 20;

/// Frames a second the view aims at.
const FRAME_RATE: f64 = 60.0;

/// A command with the way back to the page that sent it.
type Request = (Command, oneshot::Sender<Result<Reply, String>>);

/// What every connection shares.
struct Shared {
    /// The latest state frame.
    frames: watch::Receiver<Arc<Vec<u8>>>,
    /// The latest description (JSON) and field frame.
    meta: watch::Receiver<Arc<(String, Vec<u8>)>>,
    /// Commands to the simulation thread.
    commands: mpsc::Sender<Request>,
    /// The origins a page may connect from.
    origins: Vec<String>,
}

/// `swarm serve`.
pub fn serve(args: &ServeArgs, verbosity: Verbosity) -> Result<ExitCode> {
    let overrides = crate::load::parse_overrides(&args.set)?;
    let limits = crate::run_limits(swarm_scenario::DEFAULT_MAX_VEHICLES);
    let view = if args.target.is_dir() {
        anyhow::ensure!(
            overrides.is_empty(),
            "--set changes a scenario; {} is a run directory, replayed as it was recorded",
            args.target.display()
        );
        View::Replay(Box::new(Replay::open(&args.target, limits)?))
    } else {
        let (_, scenario) = swarm_scenario::load(&args.target, &overrides, limits)?;
        View::Live(Box::new(
            Live::new(&args.target, scenario, limits).map_err(anyhow::Error::msg)?,
        ))
    };
    let host: std::net::IpAddr = args
        .host
        .parse()
        .with_context(|| format!("--host {}: not an IP address", args.host))?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("cannot start the server's runtime")?;
    runtime.block_on(run_server(
        SocketAddr::new(host, args.port),
        view,
        &args.target,
        verbosity,
    ))
}

async fn run_server(
    addr: SocketAddr,
    view: View,
    target: &Path,
    verbosity: Verbosity,
) -> Result<ExitCode> {
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .with_context(|| format!("cannot listen on {addr}"))?;
    let bound = listener.local_addr().context("cannot read the address")?;
    let port = bound.port();
    let origins = [
        bound.ip().to_string(),
        "localhost".into(),
        "127.0.0.1".into(),
    ]
    .iter()
    .map(|h| format!("http://{h}:{port}"))
    .collect();
    let (frame_tx, frame_rx) = watch::channel(Arc::new(Vec::new()));
    let (meta_tx, meta_rx) = watch::channel(Arc::new((view.meta(), view.field())));
    let (command_tx, command_rx) = mpsc::channel::<Request>(256);
    let stop = Arc::new(AtomicBool::new(false));
    let simulation = {
        let stop = Arc::clone(&stop);
        std::thread::Builder::new()
            .name("swarm-serve".into())
            .spawn(move || simulate(view, command_rx, frame_tx, meta_tx, &stop))
            .context("cannot start the simulation thread")?
    };
    let shared = Arc::new(Shared {
        frames: frame_rx,
        meta: meta_rx,
        commands: command_tx,
        origins,
    });
    let app = axum::Router::new()
        .route("/", get(page))
        .route("/ws", get(socket))
        .fallback(|| async { (StatusCode::NOT_FOUND, "swarm serve serves / and /ws only\n") })
        .with_state(shared);
    if verbosity != Verbosity::Quiet {
        println!(
            "swarm serve: {} at http://{bound}/ (Ctrl-C stops)",
            target.display()
        );
    }
    use std::io::Write;
    let _ = std::io::stdout().flush();
    axum::serve(listener, app)
        .with_graceful_shutdown(shutdown())
        .await
        .context("the server failed")?;
    stop.store(true, Ordering::Relaxed);
    let _ = simulation.join();
    if verbosity != Verbosity::Quiet {
        println!("swarm serve: stopped");
    }
    Ok(ExitCode::SUCCESS)
}

/// Resolves on Ctrl-C or SIGTERM.
async fn shutdown() {
    let mut term = match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
        Ok(term) => term,
        Err(_) => return std::future::pending().await,
    };
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {}
        _ = term.recv() => {}
    }
}

/// The simulation thread: applies commands, advances, and publishes frames at about
/// [`FRAME_RATE`] a second, until `stop`.
fn simulate(
    mut view: View,
    mut commands: mpsc::Receiver<Request>,
    frames: watch::Sender<Arc<Vec<u8>>>,
    meta: watch::Sender<Arc<(String, Vec<u8>)>>,
    stop: &AtomicBool,
) {
    let period = Duration::from_secs_f64(1.0 / FRAME_RATE);
    let mut revision = view.revision();
    let (mut window_start, mut window_steps, mut sps) = (Instant::now(), 0u64, 0.0f32);
    while !stop.load(Ordering::Relaxed) {
        let started = Instant::now();
        while let Ok((command, reply)) = commands.try_recv() {
            let _ = reply.send(view.apply(command));
        }
        if view.revision() != revision {
            revision = view.revision();
            meta.send_replace(Arc::new((view.meta(), view.field())));
        }
        window_steps += view.advance();
        let elapsed = window_start.elapsed().as_secs_f64();
        if elapsed >= 0.5 {
            sps = (window_steps as f64 / elapsed) as f32;
            (window_start, window_steps) = (Instant::now(), 0);
        }
        if !view.playing() {
            sps = 0.0;
        }
        frames.send_replace(Arc::new(view.frame(sps)));
        if let Some(rest) = period.checked_sub(started.elapsed()) {
            std::thread::sleep(rest);
        }
    }
}

async fn page() -> Response {
    (
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        PAGE,
    )
        .into_response()
}

/// Upgrades to the WebSocket, for pages of this server's own origin (or clients that send
/// none, which no browser is).
async fn socket(
    ws: WebSocketUpgrade,
    headers: HeaderMap,
    State(shared): State<Arc<Shared>>,
) -> Response {
    if let Some(origin) = headers.get(header::ORIGIN) {
        let allowed = origin
            .to_str()
            .is_ok_and(|o| shared.origins.iter().any(|a| a == o));
        if !allowed {
            return (StatusCode::FORBIDDEN, "this origin may not connect\n").into_response();
        }
    }
    ws.max_message_size(MAX_MESSAGE_BYTES)
        .max_frame_size(MAX_MESSAGE_BYTES)
        .on_upgrade(move |socket| connection(socket, shared))
}

fn error_text(message: &str) -> Message {
    Message::Text(
        serde_json::json!({"type": "error", "message": message})
            .to_string()
            .into(),
    )
}

/// One page: the description, then every new frame out; commands in, each answered with an
/// error frame when it fails.
async fn connection(socket: WebSocket, shared: Arc<Shared>) {
    let (mut out, mut incoming) = socket.split();
    let (mut frames, mut meta) = (shared.frames.clone(), shared.meta.clone());
    let (reply_tx, mut reply_rx) = mpsc::channel::<Message>(16);
    let send_meta = |m: &(String, Vec<u8>)| {
        [
            Message::Text(m.0.clone().into()),
            Message::Binary(m.1.clone().into()),
        ]
    };
    let first = meta.borrow_and_update().clone();
    for m in send_meta(&first) {
        if out.send(m).await.is_err() {
            return;
        }
    }
    loop {
        tokio::select! {
            changed = frames.changed() => {
                if changed.is_err() { break; }
                let frame = frames.borrow_and_update().clone();
                if out.send(Message::Binary(frame.as_ref().clone().into())).await.is_err() { break; }
            }
            changed = meta.changed() => {
                if changed.is_err() { break; }
                let m = meta.borrow_and_update().clone();
                let mut failed = false;
                for m in send_meta(&m) {
                    failed |= out.send(m).await.is_err();
                }
                if failed { break; }
            }
            Some(reply) = reply_rx.recv() => {
                if out.send(reply).await.is_err() { break; }
            }
            message = incoming.next() => {
                let message = match message {
                    Some(Ok(m)) => m,
                    // A message over the limit or a broken frame ends this connection only.
                    Some(Err(_)) | None => break,
                };
                let text = match message {
                    Message::Text(t) => t,
                    Message::Close(_) => break,
                    Message::Ping(_) | Message::Pong(_) => continue,
                    Message::Binary(_) => {
                        let _ = reply_tx.send(error_text("commands are JSON text, not binary")).await;
                        continue;
                    }
                };
                if text.len() > MAX_COMMAND_BYTES {
                    let m = format!("a command is at most {MAX_COMMAND_BYTES} bytes; this one is {}", text.len());
                    let _ = reply_tx.send(error_text(&m)).await;
                    continue;
                }
                let command: Command = match serde_json::from_str(text.as_str()) {
                    Ok(c) => c,
                    Err(e) => {
                        let _ = reply_tx.send(error_text(&format!("not a command: {e}"))).await;
                        continue;
                    }
                };
                let (tx, rx) = oneshot::channel();
                if shared.commands.send((command, tx)).await.is_err() { break; }
                let replies = reply_tx.clone();
                tokio::spawn(async move {
                    let m = match rx.await {
                        Ok(Ok(Reply::Done)) => Message::Text(r#"{"type":"ok"}"#.into()),
                        Ok(Ok(Reply::Saved(ron))) => Message::Text(
                            serde_json::json!({"type": "saved", "ron": ron}).to_string().into(),
                        ),
                        Ok(Err(e)) => error_text(&e),
                        Err(_) => return,
                    };
                    let _ = replies.send(m).await;
                });
            }
        }
    }
}
