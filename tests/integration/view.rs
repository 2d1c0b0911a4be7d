//! The replay page in a real browser: Debian's chromium, headless. Load the page of a mapped
//! demo leg at two time steps; no console error, a non-blank canvas, and the drawn scene (robots
//! and payloads) moves between the steps. Without chromium the test prints "skipped: no
//! chromium" and passes, unless RAFFAELLO_REQUIRE_BROWSER=1 (`RAFFAELLO_CHROMIUM` names the binary).

use crate::common::run_in;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The browser: `RAFFAELLO_CHROMIUM` when set, else the first of chromium, chromium-browser,
/// google-chrome that runs.
fn chromium() -> Option<PathBuf> {
    let names: Vec<String> = match std::env::var("RAFFAELLO_CHROMIUM") {
        Ok(b) => vec![b],
        Err(_) => ["chromium", "chromium-browser", "google-chrome"]
            .map(String::from)
            .to_vec(),
    };
    for name in names {
        if let Ok(o) = Command::new(&name).arg("--version").output() {
            if o.status.success() {
                return Some(PathBuf::from(&name));
            }
        }
    }
    None
}

fn browser(bin: &Path, profile: &Path, extra: &[&str], url: &str) -> (String, String) {
    let o = Command::new(bin)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--enable-unsafe-swiftshader",
            "--use-angle=swiftshader",
            "--window-size=1000,700",
            "--hide-scrollbars",
            "--virtual-time-budget=4000",
            "--enable-logging=stderr",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(url)
        .output()
        .expect("chromium runs");
    assert!(
        o.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn attr(dom: &str, name: &str) -> String {
    let div = dom
        .find("id=\"status\"")
        .map(|i| &dom[i..])
        .expect("status element in the DOM");
    let key = format!("data-{name}=\"");
    let s = div
        .find(&key)
        .map(|i| &div[i + key.len()..])
        .unwrap_or_else(|| panic!("{name} in {div:.300}"));
    s[..s.find('"').unwrap()].to_string()
}

fn rgb(path: &Path) -> (usize, usize, Vec<u8>) {
    let mut dec = png::Decoder::new(std::fs::File::open(path).unwrap());
    dec.set_transformations(png::Transformations::normalize_to_color8());
    let mut rd = dec.read_info().unwrap();
    let mut buf = vec![0; rd.output_buffer_size()];
    let info = rd.next_frame(&mut buf).unwrap();
    let ch = info.color_type.samples();
    let px = buf.chunks(ch).flat_map(|p| [p[0], p[1], p[2]]).collect();
    (info.width as usize, info.height as usize, px)
}

#[test]
fn replay_page_renders_and_the_robots_move() {
    let Some(bin) = chromium() else {
        if std::env::var("RAFFAELLO_REQUIRE_BROWSER").as_deref() == Ok("1") {
            panic!("RAFFAELLO_REQUIRE_BROWSER=1 but no chromium found");
        }
        println!("skipped: no chromium");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let o = run_in(root, &["mission", "demo", "--out", "m.csv"]);
    assert!(o.status.success());
    let o = run_in(
        root,
        &[
            "map-at", "m.csv", "--leg", "5.2", "--x", "-2.876", "0.0012", "0.78", "--scale", "1/2000", "--out", "map",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run_in(root, &["view", "map", "--out", "view"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = root.join("view/5.2.html");
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(no_fetch(&html), "the page loads nothing from the network");
    let n = std::fs::read_to_string(root.join("map/legs/5.2/trajectory.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    let url = |q: &str| format!("file://{}?{q}", page.display());

    // The run's added parts are on the slider too: the approach from park and the lead-in.
    for (part, i) in [("approach", 0), ("lead_in", 3)] {
        let profile = root.join(format!("profile_{part}"));
        let (dom, _) = browser(&bin, &profile, &["--dump-dom"], &url(&format!("part={part}&i={i}")));
        assert_eq!(
            attr(&dom, "errors"),
            "0",
            "console error: {}",
            attr_or(&dom, "last-error")
        );
        assert_eq!(attr(&dom, "part"), part, "the page did not step into the {part}");
        assert_eq!(attr(&dom, "step"), format!("{part}:{i}"));
    }

    let mut shots = Vec::new();
    for (i, k) in [0, n - 1].into_iter().enumerate() {
        let profile = root.join(format!("profile{i}"));
        let (dom, log) = browser(&bin, &profile, &["--dump-dom"], &url(&format!("k={k}")));
        assert_eq!(
            attr(&dom, "ready"),
            "1",
            "page did not finish: {}",
            attr_or(&dom, "last-error")
        );
        assert_eq!(
            attr(&dom, "errors"),
            "0",
            "console error: {}",
            attr_or(&dom, "last-error")
        );
        assert_eq!(attr(&dom, "step"), k.to_string());
        let lit: f64 = attr(&dom, "nonblank").parse().unwrap();
        let all: f64 = attr(&dom, "pixels").parse().unwrap();
        assert!(lit / all > 0.02, "canvas nearly blank: {lit} of {all} pixels drawn");
        for l in log.lines() {
            assert!(
                !(l.contains("CONSOLE") && (l.contains("Uncaught") || l.contains("Error"))),
                "{l}"
            );
        }
        let shot = root.join(format!("shot{i}.png"));
        let arg = format!("--screenshot={}", shot.display());
        browser(&bin, &profile, &[&arg], &url(&format!("k={k}&hud=0")));
        shots.push(rgb(&shot));
        if let Ok(keep) = std::env::var("RAFFAELLO_VIEW_SCREENSHOT") {
            // Keep the screenshot with the HUD (for results/view/).
            let with_hud = format!("--screenshot={keep}_{k}.png");
            browser(&bin, &profile, &[&with_hud], &url(&format!("k={k}")));
        }
    }
    let (w, h, a) = &shots[0];
    let (w2, h2, b) = &shots[1];
    assert_eq!((w, h), (w2, h2));
    let distinct: std::collections::HashSet<&[u8]> = a.chunks(3).collect();
    assert!(distinct.len() > 50, "screenshot is blank ({} colours)", distinct.len());
    let moved = a
        .chunks(3)
        .zip(b.chunks(3))
        .filter(|(p, q)| {
            p.iter()
                .zip(q.iter())
                .map(|(x, y)| (*x as i32 - *y as i32).abs())
                .sum::<i32>()
                > 30
        })
        .count();
    println!(
        "view: {moved} of {} pixels differ between samples 0 and {}",
        w * h,
        n - 1
    );
    assert!(
        moved > 500,
        "the scene did not move between the two steps ({moved} pixels differ)"
    );
}

fn attr_or(dom: &str, name: &str) -> String {
    let key = format!("data-{name}=\"");
    dom.find(&key)
        .map(|i| {
            let s = &dom[i + key.len()..];
            s[..s.find('"').unwrap_or(s.len())].to_string()
        })
        .unwrap_or_default()
}

/// No external script, image or style sheet in the page (URLs in licence comments are fine).
fn no_fetch(html: &str) -> bool {
    !html.contains("src=\"http") && !html.contains("href=\"http") && !html.contains("<link ")
}

/// Frames in an APNG (`acTL` chunk), `None` for a still PNG.
fn apng_frames(path: &Path) -> Option<u32> {
    let d = std::fs::read(path).unwrap();
    let mut i = 8;
    while i + 8 <= d.len() {
        let n = u32::from_be_bytes(d[i..i + 4].try_into().unwrap()) as usize;
        if &d[i + 4..i + 8] == b"acTL" {
            return Some(u32::from_be_bytes(d[i + 8..i + 12].try_into().unwrap()));
        }
        i += 12 + n;
    }
    None
}

#[test]
fn view_with_a_dataset_embeds_frames_and_writes_the_frame_animation() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    assert!(run_in(root, &["mission", "demo", "--out", "m.csv"]).status.success());
    let mut args = crate::common::DEMO_LEG_1_1_AT_X.to_vec();
    args.extend(["--out", "map"]);
    let o = run_in(root, &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run_in(root, &["dataset", "map", "--out", "ds", "--every", "40"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The dataset command writes the robot trajectories too, and says why the jobs are missing.
    assert!(root.join("ds/robot/1.1_r1.yaml").is_file() && root.join("ds/robot/1.1_joints.csv").is_file());
    assert!(!root.join("ds/robot/1.1.JBI").exists());
    assert!(String::from_utf8_lossy(&o.stderr).contains("INFORM jobs not written"));
    let frames = std::fs::read_dir(root.join("ds/frames")).unwrap().count();
    assert!(frames >= 3);

    let o = run_in(root, &["view", "map", "--out", "view", "--dataset", "ds", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rep: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(rep[0]["embedded_frames"].as_u64().unwrap() as usize, frames);
    // The page's worst constraint per sample reproduces the map's g_max column.
    assert!(rep[0]["g_max_difference"].as_f64().unwrap() < 1e-9, "{rep}");
    let html = std::fs::read_to_string(root.join("view/1.1.html")).unwrap();
    assert_eq!(html.matches("data:image/png;base64,").count(), frames);
    assert_eq!(apng_frames(&root.join("view/1.1_frames.png")), Some(frames as u32));
    // The MP4 exists exactly when ffmpeg does.
    let ffmpeg = Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success());
    let mp4 = root.join("view/1.1_frames.mp4");
    assert_eq!(rep[0]["replay_mp4"].is_string(), ffmpeg, "{rep}");
    assert_eq!(mp4.is_file() && std::fs::metadata(&mp4).unwrap().len() > 1000, ffmpeg);

    // A dataset without this piece's frames is an error naming the folder.
    std::fs::create_dir_all(root.join("empty/frames")).unwrap();
    let o = run_in(root, &["view", "map", "--out", "v2", "--dataset", "empty"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("empty/frames"));
}
