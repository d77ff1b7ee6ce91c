//! `cargo xtask view RUN_DIR [RUN_DIR...]`: the animated 3-D view of runs
//! that `simulate` wrote: `view.html` in each run folder, a side-by-side page
//! of two or more, and, on request, a still (PNG) or an animation (GIF)
//! rendered from the same page by a headless Chromium or Chrome.

use crate::output::{lock_folder, read_text, write_atomic};
use anyhow::{Context, Result, bail};
use gastric_mill::activation::SpikeTable;
use gastric_mill::model::MillModel;
use gastric_mill::overrides::Overrides;
use gastric_mill::simulate::RunRecord;
use mill_view::render::{Capture, captured_pngs, decode_png, gif};
use mill_view::{Frame, cusp_mismatch, frames_from_csv};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[derive(clap::Args)]
pub struct Args {
    /// Run folders written by `cargo xtask simulate` (several: also one page of all, side by side).
    #[arg(required = true)]
    runs: Vec<PathBuf>,
    /// The model file the runs were made with, when not the shipped one
    /// (its geometry draws them; checked against the runs' cusps).
    #[arg(long)]
    model: Option<PathBuf>,
    /// The side-by-side page of several runs [default: view-<names>.html beside the first run folder].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Render a still of the page (all its runs) at --at, as PNG.
    #[arg(long, value_name = "FILE.png")]
    png: Option<PathBuf>,
    /// Time of the still, s.
    #[arg(long, default_value_t = 5.0)]
    at: f64,
    /// Render an animation of the page from --from to --to, as GIF.
    #[arg(long, value_name = "FILE.gif")]
    gif: Option<PathBuf>,
    /// Start of the animation, s [default: the start of the first run's last cycle].
    #[arg(long)]
    from: Option<f64>,
    /// End of the animation, s [default: the end of that cycle].
    #[arg(long)]
    to: Option<f64>,
    /// Frames per second of the animation (played in real time).
    #[arg(long, default_value_t = 10.0)]
    fps: f64,
    /// Size of the picture, WIDTHxHEIGHT px, exactly: runs side by side share
    /// its width, each scene above its raster and cusp traces (0.3 of the height).
    #[arg(long, default_value = "640x480")]
    size: String,
    /// Camera of the pictures (frontal: the teeth are seen closing).
    #[arg(long, value_enum, default_value = "frontal")]
    camera: Camera,
    /// Labels in the pictures: any of muscles, ossicles, teeth, comma-separated
    /// (e.g. --labels teeth,ossicles).
    #[arg(long, value_delimiter = ',', value_enum)]
    labels: Vec<Label>,
    /// Pictures without the teeth's magnified inset.
    #[arg(long)]
    no_inset: bool,
    /// Colour the paths by activation or by force in the pictures.
    #[arg(long, value_enum, default_value = "activation")]
    colour: Colour,
    /// With --png or --gif: also (re)write the runs' view pages, which
    /// pictures alone leave as they are (they render from a temporary page).
    #[arg(long)]
    pages: bool,
    /// The browser that renders pictures [default: chromium, chromium-browser,
    /// google-chrome or google-chrome-stable on PATH, or $GASTRIC_MILL_BROWSER].
    #[arg(long)]
    browser: Option<PathBuf>,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Camera {
    Oblique,
    Dorsal,
    Lateral,
    Frontal,
}

#[derive(Clone, Copy, PartialEq, clap::ValueEnum)]
enum Label {
    Muscles,
    Ossicles,
    Teeth,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Colour {
    Activation,
    Force,
}

/// One run folder, read back for its view.
struct Folder {
    dir: PathBuf,
    name: String,
    record: RunRecord,
    model: MillModel,
    /// The lateral gap below which the teeth count as closed, mm.
    closed_below: f64,
    frames: Vec<Frame>,
    spikes: Option<SpikeTable>,
    rates: Option<mill_view::Rates>,
    info: String,
}

fn read_folder(dir: &Path, model_file: Option<&Path>) -> Result<Folder> {
    let crate::compare::RunFiles {
        name,
        record,
        spikes,
    } = crate::compare::read_run_files(dir)?;
    // The model as the run had it: its file and its --set overrides (those
    // of its input are not applied to a model file).
    let set = Overrides::parse(&record.overrides)
        .with_context(|| format!("{}: its overrides", dir.join("run.json").display()))?;
    let (model, cfg) = gastric_mill::geometry::load_model(model_file, &set)?;
    // Records of older versions do not carry the closed threshold: the
    // model file's.
    let closed_below = record
        .closed_gap_below_mm
        .unwrap_or_else(|| cfg.closed_gap_below(&model));
    let csv = dir.join("trajectory.csv");
    let text = crate::output::read_output(&csv, &Default::default())?;
    let times = gastric_mill::runs::check_trajectory(&csv.display().to_string(), &record, &text)?;
    // The frames simulate kept: by the rows' own interval (which --output-step
    // may have changed) and the run's duration (an incomplete run ends early).
    let stride = mill_view::stride(times.interval, record.duration.unwrap_or(times.last));
    let frames = frames_from_csv(&csv.display().to_string(), &text, stride)?;
    let (off, at) = cusp_mismatch(model.skeleton(), &frames);
    if !(off <= 1e-9) {
        bail!(
            "{}: the geometry of {} does not reproduce this run's cusps (off by {off:.3e} mm \
             at t = {at} s): the run was made with another model; pass the one it used with --model",
            dir.display(),
            model_file.map_or("the shipped model".to_owned(), |p| p.display().to_string())
        );
    }
    let net = dir.join("network.csv");
    let rates = if net.exists() {
        Some(mill_view::Rates::from_csv(
            &net.display().to_string(),
            &read_text(&net)?,
        )?)
    } else {
        None
    };
    let r = &record;
    let info = run_folder::info(
        &r.input,
        &r.integrator,
        &r.model_hash,
        &r.overrides,
        &r.muscle_modulators,
        r.complete,
    );
    Ok(Folder {
        dir: dir.to_path_buf(),
        name,
        record,
        model,
        closed_below,
        frames,
        spikes,
        rates,
        info,
    })
}

fn view_run(f: &Folder) -> mill_view::Run<'_> {
    mill_view::Run {
        name: &f.name,
        info: &f.info,
        skeleton: f.model.skeleton(),
        load: f.model.external_load().config(),
        frames: &f.frames,
        spikes: f.spikes.as_ref(),
        rates: f.rates.as_ref(),
        cycles: &f.record.cycles,
        closed_below: f.closed_below,
    }
}

pub fn run(args: &Args) -> Result<()> {
    let (w, h) = parse_size(&args.size)?;
    // Check the picture requests before anything is written.
    let still = args.png.as_ref().map(|p| {
        (
            p,
            Capture {
                from: args.at,
                to: args.at,
                fps: 1.0,
                width: w,
                height: h,
            },
        )
    });
    for (path, ext) in [(&args.png, "png"), (&args.gif, "gif")] {
        if let Some(p) = path
            && p.extension().and_then(|e| e.to_str()) != Some(ext)
        {
            bail!("{}: the file name must end in .{ext}", p.display());
        }
    }
    if let Some((_, c)) = &still {
        c.check().map_err(|e| anyhow::anyhow!("--png: {e}"))?;
    }
    let folders: Vec<Folder> = args
        .runs
        .iter()
        .map(|d| read_folder(d, args.model.as_deref()))
        .collect::<Result<_>>()?;
    // Every time asked is checked against every run before anything is
    // written or a browser started.
    if let Some((_, c)) = &still {
        for f in &folders {
            let end = f.frames.last().map_or(0.0, |fr| fr.t);
            if !(c.from >= 0.0 && c.from <= end) {
                bail!(
                    "--at {} s is outside {} (0 to {end} s); nothing was written",
                    c.from,
                    f.dir.display()
                );
            }
        }
    }
    let animation = match &args.gif {
        None => None,
        Some(p) => {
            let (from, to) = animation_span(&folders[0], args.from, args.to)?;
            let c = Capture {
                from,
                to,
                fps: args.fps,
                width: w,
                height: h,
            };
            c.check().map_err(|e| anyhow::anyhow!("--gif: {e}"))?;
            Some((p, c))
        }
    };
    let browser = if still.is_some() || animation.is_some() {
        Some(find_browser(args.browser.as_deref())?)
    } else {
        None
    };
    // Pictures alone leave the pages as they are: they render from a
    // temporary copy of the page (removed afterwards) unless --pages asks
    // for the pages too.
    let scratch = if browser.is_some() && !args.pages {
        Some(tempfile::tempdir().context("cannot make a temporary folder for the page")?)
    } else {
        None
    };
    let mut pages = Vec::new();
    for f in &folders {
        let html = mill_view::page(&f.name, &[view_run(f)])?;
        if let Some(scratch) = &scratch {
            let path = scratch.path().join(format!("{}.html", pages.len()));
            std::fs::write(&path, html.as_bytes())
                .with_context(|| format!("cannot write {}", path.display()))?;
            pages.push(path);
            continue;
        }
        let parent = f.dir.parent().unwrap_or(Path::new("."));
        let _lock = lock_folder(parent)?;
        let path = f.dir.join("view.html");
        write_atomic(&path, html.as_bytes())?;
        println!("wrote {}", path.display());
        pages.push(path);
    }
    let page = if folders.len() > 1 {
        let names: Vec<&str> = folders.iter().map(|f| f.name.as_str()).collect();
        let runs: Vec<mill_view::Run> = folders.iter().map(view_run).collect();
        let html = mill_view::page(&names.join(" and "), &runs)?;
        if let Some(scratch) = scratch.as_ref().filter(|_| args.out.is_none()) {
            let path = scratch.path().join("pair.html");
            std::fs::write(&path, html.as_bytes())
                .with_context(|| format!("cannot write {}", path.display()))?;
            path
        } else {
            let path = args.out.clone().unwrap_or_else(|| {
                folders[0]
                    .dir
                    .parent()
                    .unwrap_or(Path::new("."))
                    .join(format!("view-{}.html", names.join("-")))
            });
            let _lock = lock_folder(path.parent().unwrap_or(Path::new(".")))?;
            write_atomic(&path, html.as_bytes())?;
            println!("wrote {}", path.display());
            path
        }
    } else {
        pages.remove(0)
    };
    let browser = match browser {
        Some(b) => b,
        None => return Ok(()),
    };
    let labels: Vec<&str> = [
        (Label::Muscles, "muscles"),
        (Label::Ossicles, "ossicles"),
        (Label::Teeth, "teeth"),
    ]
    .into_iter()
    .filter(|(l, _)| args.labels.contains(l))
    .map(|(_, n)| n)
    .collect();
    let look = format!(
        "&view={}&colour={}&labels={}&inset={}",
        match args.camera {
            Camera::Oblique => "oblique",
            Camera::Dorsal => "dorsal",
            Camera::Lateral => "lateral",
            Camera::Frontal => "frontal",
        },
        match args.colour {
            Colour::Activation => "activation",
            Colour::Force => "force",
        },
        labels.join(","),
        if args.no_inset { "off" } else { "on" }
    );
    if let Some((out, c)) = still {
        let pngs = render(&browser, &page, &c, &look)?;
        write_atomic(out, &pngs[0])?;
        println!("wrote {} (t = {} s)", out.display(), seconds(c.from));
    }
    if let Some((out, c)) = animation {
        let pngs = render(&browser, &page, &c, &look)?;
        let pictures = pngs
            .iter()
            .map(|p| decode_png(p))
            .collect::<Result<Vec<_>, _>>()?;
        let bytes = gif(&pictures, c.fps)?;
        write_atomic(out, &bytes)?;
        println!(
            "wrote {} ({} frames, {} to {} s at {} fps, {})",
            out.display(),
            pictures.len(),
            seconds(c.from),
            seconds(c.to),
            c.fps,
            gastric_mill::limits::human_bytes(bytes.len() as f64)
        );
    }
    Ok(())
}

/// A time as a message prints it: to the millisecond, without trailing
/// zeros (`42.43`, not `42.430000000000064`).
fn seconds(t: f64) -> String {
    let s = format!("{t:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_owned()
}

/// The animation's span: as given, else the first run's last cycle (else its last 10 s).
fn animation_span(f: &Folder, from: Option<f64>, to: Option<f64>) -> Result<(f64, f64)> {
    let end = f.frames.last().map_or(0.0, |fr| fr.t);
    let (a, b) = match f.record.cycles.last() {
        Some(c) => (c.start, c.end.min(end)),
        None => ((end - 10.0).max(0.0), end),
    };
    let (a, b) = (from.unwrap_or(a), to.unwrap_or(b));
    if !(a >= 0.0 && a <= end && b <= end) {
        bail!(
            "--from {} s to --to {} s is not within {} (0 to {} s); nothing was written",
            seconds(a),
            seconds(b),
            f.dir.display(),
            seconds(end)
        );
    }
    Ok((a, b))
}

fn parse_size(s: &str) -> Result<(u32, u32)> {
    let bad = || anyhow::anyhow!("--size `{s}`: expected WIDTHxHEIGHT in px, e.g. 640x480");
    let (a, b) = s.split_once('x').ok_or_else(bad)?;
    Ok((
        a.trim().parse().map_err(|_| bad())?,
        b.trim().parse().map_err(|_| bad())?,
    ))
}

/// The headless browser: `--browser`, else $GASTRIC_MILL_BROWSER, else the
/// first of the usual names on PATH.
pub fn find_browser(given: Option<&Path>) -> Result<PathBuf> {
    if let Some(p) = given {
        return Ok(p.to_path_buf());
    }
    if let Some(p) = std::env::var_os("GASTRIC_MILL_BROWSER") {
        return Ok(PathBuf::from(p));
    }
    let names = [
        "chromium",
        "chromium-browser",
        "google-chrome",
        "google-chrome-stable",
    ];
    let path = std::env::var_os("PATH").unwrap_or_default();
    for dir in std::env::split_paths(&path) {
        for n in names {
            let p = dir.join(n);
            if p.is_file() {
                return Ok(p);
            }
        }
    }
    let mac = Path::new("/Applications/Google Chrome.app/Contents/MacOS/Google Chrome");
    if mac.is_file() {
        return Ok(mac.to_path_buf());
    }
    bail!(
        "pictures are rendered by a headless Chromium or Chrome, and none was found \
         (looked for {} on PATH); install one (Debian: apt-get install chromium) \
         or name it with --browser",
        names.join(", ")
    )
}

/// A file:// URL of an absolute path, percent-encoding what a URL cannot hold.
fn file_url(path: &Path) -> Result<String> {
    let abs = std::fs::canonicalize(path)
        .with_context(|| format!("cannot resolve {}", path.display()))?;
    let mut url = String::from("file://");
    for b in abs.to_string_lossy().bytes() {
        if b.is_ascii_alphanumeric() || b"/-_.~".contains(&b) {
            url.push(b as char);
        } else {
            url.push_str(&format!("%{b:02X}"));
        }
    }
    Ok(url)
}

/// The frames of a capture of `page`, drawn by the browser in one headless
/// run (`--dump-dom`), stopped if it takes longer than a minute plus a
/// second per frame.
fn render(browser: &Path, page: &Path, c: &Capture, look: &str) -> Result<Vec<Vec<u8>>> {
    let profile = tempfile::tempdir().context("cannot make a browser profile folder")?;
    let url = format!("{}{}{look}", file_url(page)?, c.fragment());
    let mut cmd = Command::new(browser);
    cmd.args([
        "--headless",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-extensions",
        "--virtual-time-budget=600000",
        "--dump-dom",
    ])
    .arg(format!("--user-data-dir={}", profile.path().display()));
    if crate::test::is_root() {
        // Chromium's sandbox does not run as root.
        cmd.arg("--no-sandbox");
    }
    let mut child = cmd
        .arg(&url)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("cannot start the browser {}", browser.display()))?;
    let mut stdout = child.stdout.take().context("no browser output")?;
    let mut stderr = child.stderr.take().context("no browser output")?;
    let out = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut stdout, &mut s).map(|_| s)
    });
    let err = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut stderr, &mut s);
        s
    });
    let limit = Duration::from_secs(60 + c.frames() as u64);
    let started = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait()? {
            break s;
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            bail!(
                "the browser {} did not finish rendering within {} s; stopped it",
                browser.display(),
                limit.as_secs()
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let dom = out
        .join()
        .map_err(|_| anyhow::anyhow!("reading the browser's output failed"))?
        .context("cannot read the browser's output")?;
    let log = err.join().unwrap_or_default();
    if !status.success() {
        bail!(
            "the browser {} failed ({status}): {}",
            browser.display(),
            log.lines().rev().take(5).collect::<Vec<_>>().join(" | ")
        );
    }
    Ok(captured_pngs(&dom)?)
}
