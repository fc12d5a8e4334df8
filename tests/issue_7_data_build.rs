//! `gvln data build` / `gvln data audit` end to end (issue 7): a fresh build passes the audit and is
//! byte-identical for 1 and 2 threads; deliberately corrupted copies (bad markup, a missing image, an extra
//! `<image>`, a coordinate of 1001) fail it with a non-zero exit and a listing; the exported rows read back
//! with an independent JSON reader into what LLaMA-Factory / ms-swift expect (one `<image>` per image).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn gvln(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gvln"))
        .args(args)
        .output()
        .expect("run gvln")
}

/// A scratch directory under Cargo's per-target temp dir (not the system's: the shared build of
/// [`fresh`] outlives every test, so a per-process name there would pile up run after run).
fn tmp(name: &str) -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("issue7-{name}"))
}

/// `gvln data build --split train --seed 3` of `episodes` into a fresh `dir`, then `extra` flags.
fn data_build(dir: &Path, episodes: &str, threads: &str, extra: &[&str]) -> Output {
    let _ = std::fs::remove_dir_all(dir);
    let mut args = vec![
        "data",
        "build",
        "--split",
        "train",
        "--episodes",
        episodes,
        "--seed",
        "3",
        "--threads",
        threads,
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    gvln(&args)
}

fn build(dir: &Path, threads: &str) {
    let out = data_build(dir, "6", threads, &["--quiet"]);
    assert!(
        out.status.success(),
        "build failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The build shared by the tests (made once).
fn fresh() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = tmp("fresh");
        build(&d, "2");
        d
    })
}

/// Every file under `dir` (relative path → bytes), `stats.json` without its timing and thread fields.
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, d: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
                let mut bytes = std::fs::read(&p).unwrap();
                if rel == "stats.json" {
                    let mut v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                    for k in ["seconds", "samples_per_s", "threads", "export_cpu_s"] {
                        v.as_object_mut().unwrap().remove(k);
                    }
                    // The GEAR summary names its (different) directory.
                    v["gear"]["gear_set"].as_object_mut().unwrap().remove("dir");
                    bytes = v.to_string().into_bytes();
                }
                out.insert(rel, bytes);
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn copy_dir(from: &Path, to: &Path) {
    let _ = std::fs::remove_dir_all(to);
    for (rel, bytes) in tree_raw(from) {
        let p = to.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
}

fn tree_raw(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((p.strip_prefix(dir).unwrap().to_path_buf(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out
}

fn audit(dir: &Path) -> (bool, String) {
    let out = gvln(&["data", "audit", dir.to_str().unwrap()]);
    (out.status.success(), String::from_utf8_lossy(&out.stdout).into_owned())
}

#[test]
fn fresh_build_passes_the_audit_and_reads_as_trainers_expect() {
    let dir = fresh();
    let (ok, text) = audit(dir);
    assert!(ok, "{text}");
    let stats: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("stats.json")).unwrap()).unwrap();
    let n = stats["samples"].as_u64().unwrap() as usize;
    assert!(n > 0, "{stats}");
    let rows: Vec<serde_json::Value> =
        serde_json::from_slice(&std::fs::read(dir.join("sharegpt.json")).unwrap()).unwrap();
    let swift: Vec<serde_json::Value> = std::fs::read_to_string(dir.join("swift.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!((rows.len(), swift.len()), (n, n));
    let mut actions = BTreeMap::<String, u64>::new();
    for (r, s) in rows.iter().zip(&swift) {
        assert_eq!(r, s, "sharegpt and swift rows carry the same messages and images");
        let msgs = r["messages"].as_array().unwrap();
        let images = r["images"].as_array().unwrap();
        let tokens: usize = msgs
            .iter()
            .map(|m| m["content"].as_str().unwrap().matches("<image>").count())
            .sum();
        assert_eq!(tokens, images.len());
        assert!((1..=4).contains(&images.len()));
        assert_eq!(msgs.last().unwrap()["role"], "assistant");
        for p in images {
            assert!(dir.join(p.as_str().unwrap()).is_file());
        }
        let reply = msgs.last().unwrap()["content"].as_str().unwrap();
        let json_part = &reply[reply.find("</think>").unwrap() + 8..];
        let v: serde_json::Value = serde_json::from_str(json_part.trim()).unwrap();
        *actions.entry(v["action"].as_str().unwrap().to_owned()).or_default() += 1;
    }
    let mix: BTreeMap<String, u64> = serde_json::from_value(stats["action_mix"].clone()).unwrap();
    assert_eq!(actions, mix, "stats count what the rows hold");
    let info: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("dataset_info.json")).unwrap()).unwrap();
    let e = &info["gvln_grounding_cot"];
    assert_eq!(e["formatting"], "sharegpt");
    assert_eq!(e["columns"]["messages"], "messages");
    assert_eq!(e["tags"]["role_tag"], "role");
    assert_eq!(e["tags"]["assistant_tag"], "assistant");
    // GEAR prompt rows: one per anchor of the set, prompt parts match the image list.
    let gear = std::fs::read_to_string(dir.join("gear_prompts.jsonl")).unwrap();
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("gear/manifest.json")).unwrap()).unwrap();
    assert_eq!(gear.lines().count() as u64, manifest["anchors"].as_u64().unwrap());
    // Each GEAR anchor carries its prompt: the response as gold text, and the prompt's context
    // images as arrays equal to the PNG files the prompt row names (decoded here independently).
    let set = gvln_env::gear::GearSet::open(dir.join("gear")).unwrap();
    let responses: BTreeMap<String, String> = std::fs::read_to_string(dir.join("samples.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            (
                v["id"].as_str().unwrap().to_owned(),
                v["response"].as_str().unwrap().to_owned(),
            )
        })
        .collect();
    let mut with_context = 0;
    for line in gear.lines() {
        let row: serde_json::Value = serde_json::from_str(line).unwrap();
        let id = row["anchor_id"].as_str().unwrap();
        let meta = set.meta(id).unwrap();
        assert_eq!(meta["gold_text"].as_str(), Some(responses[id].as_str()), "{id}");
        let images: Vec<&str> = row["images"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_str().unwrap())
            .collect();
        let context = set.context_images(id).unwrap();
        assert_eq!(context.len() + 1, images.len(), "{id}");
        for (arr, rel) in context.iter().zip(&images) {
            let mut r = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(dir.join(rel)).unwrap()))
                .read_info()
                .unwrap();
            let mut buf = vec![0; r.output_buffer_size().unwrap()];
            let info = r.next_frame(&mut buf).unwrap();
            assert_eq!(arr, &buf[..info.buffer_size()], "{id} {rel}");
        }
        with_context += usize::from(!context.is_empty());
    }
    assert!(with_context > 0, "some GEAR anchor has context images");
}

#[test]
fn output_is_identical_for_one_and_two_threads() {
    let one = tmp("t1");
    build(&one, "1");
    let a = tree(fresh());
    let b = tree(&one);
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (k, v) in &a {
        assert!(
            v == &b[k],
            "{k} differs between 1 and 2 threads: {} vs {}",
            String::from_utf8_lossy(&v[..v.len().min(3000)]),
            String::from_utf8_lossy(&b[k][..b[k].len().min(3000)])
        );
    }
    let _ = std::fs::remove_dir_all(one);
}

/// A teacher that cannot be reached filters every sample; the build says why (stats.json and the
/// report name the teacher's error) instead of a bare "0 exported", and exits with status 1.
#[test]
fn an_unreachable_teacher_is_reported() {
    // a port nothing listens on: connection refused
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let dir = tmp("teacher");
    let url = format!("http://127.0.0.1:{port}");
    let out = data_build(&dir, "2", "1", &["--teacher-endpoint", &url, "--teacher-model", "m"]);
    let text = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    let stats: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("stats.json")).unwrap()).unwrap();
    assert_eq!(stats["samples"], 0, "{text}");
    assert!(stats["teacher_status"]["failed"].as_u64().unwrap() > 0, "{stats}");
    let errors = stats["teacher_errors"].as_array().unwrap();
    assert!(!errors.is_empty() && errors.len() <= 5, "{stats}");
    assert!(text.contains("teacher error:"), "{text}");
    // an empty export is a failed build: a script must not go on to train on it
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("exported no samples from 2 episodes"), "{text}");
    assert!(text.contains("(no samples, so none per sample)"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn corrupted_copies_fail_the_audit() {
    let src = fresh();
    let edit = |name: &str, f: &dyn Fn(&Path)| -> String {
        let d = tmp(name);
        copy_dir(src, &d);
        f(&d);
        let (ok, text) = audit(&d);
        assert!(!ok, "{name}: the corrupted copy passed: {text}");
        let _ = std::fs::remove_dir_all(&d);
        text
    };
    let replace_first = |path: &Path, from: &str, to: &str| {
        let t = std::fs::read_to_string(path).unwrap();
        assert!(t.contains(from), "{from} not in {}", path.display());
        std::fs::write(path, t.replacen(from, to, 1)).unwrap();
    };
    let t = edit("markup", &|d| {
        replace_first(&d.join("sharegpt.json"), "</think>", "</thonk>")
    });
    assert!(t.contains("sharegpt.json row 0"), "{t}");
    let t = edit("missing-image", &|d| {
        let rows: Vec<serde_json::Value> =
            serde_json::from_slice(&std::fs::read(d.join("sharegpt.json")).unwrap()).unwrap();
        let p = rows[0]["images"][0].as_str().unwrap().to_owned();
        std::fs::remove_file(d.join(p)).unwrap();
    });
    assert!(t.contains("images"), "{t}");
    let t = edit("extra-image", &|d| {
        replace_first(&d.join("swift.jsonl"), "Instruction: ", "Instruction: <image>")
    });
    assert!(t.contains("swift.jsonl row 0") && t.contains("placeholders"), "{t}");
    let t = edit("coordinate", &|d| {
        let p = d.join("sharegpt.json");
        let mut rows: Vec<serde_json::Value> = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
        // The first response with a grounding tag gets its first x coordinate set to 1001.
        let row = rows
            .iter_mut()
            .find(|r| {
                r["messages"].as_array().unwrap().last().unwrap()["content"]
                    .as_str()
                    .unwrap()
                    .contains("|[")
            })
            .unwrap();
        let last = row["messages"].as_array_mut().unwrap().last_mut().unwrap();
        let text = last["content"].as_str().unwrap().to_owned();
        let at = text.find("|[").unwrap() + 2;
        let end = at + text[at..].find(',').unwrap();
        last["content"] = format!("{}1001{}", &text[..at], &text[end..]).into();
        std::fs::write(&p, serde_json::to_vec(&rows).unwrap()).unwrap();
    });
    assert!(t.contains("1001"), "{t}");
    // An episode's STOP rows removed from every file and another of its rows' recorded decision
    // set to STOP: the response still says otherwise, and the episode has no STOP response.
    let t = edit("forged-stop", &|d| {
        let lines: Vec<String> = std::fs::read_to_string(d.join("samples.jsonl"))
            .unwrap()
            .lines()
            .map(str::to_owned)
            .collect();
        let rows: Vec<serde_json::Value> = lines.iter().map(|l| serde_json::from_str(l).unwrap()).collect();
        let ep = rows[0]["episode_id"].clone();
        let drop: Vec<bool> = rows
            .iter()
            .map(|r| r["episode_id"] == ep && r["decision"]["action"]["action"] == "STOP")
            .collect();
        assert!(drop.iter().any(|&x| x), "episode {ep} has a STOP row to remove");
        let keep = |i: &usize| !drop[*i];
        let mut kept: Vec<serde_json::Value> = (0..rows.len()).filter(keep).map(|i| rows[i].clone()).collect();
        kept[0]["decision"]["action"] = serde_json::json!({"action": "STOP"});
        let jsonl = |v: &[serde_json::Value]| v.iter().map(|r| r.to_string() + "\n").collect::<String>();
        std::fs::write(d.join("samples.jsonl"), jsonl(&kept)).unwrap();
        let sg: Vec<serde_json::Value> =
            serde_json::from_slice(&std::fs::read(d.join("sharegpt.json")).unwrap()).unwrap();
        let sg: Vec<serde_json::Value> = (0..sg.len()).filter(keep).map(|i| sg[i].clone()).collect();
        std::fs::write(d.join("sharegpt.json"), serde_json::to_vec(&sg).unwrap()).unwrap();
        let sw: Vec<String> = std::fs::read_to_string(d.join("swift.jsonl"))
            .unwrap()
            .lines()
            .map(str::to_owned)
            .collect();
        let sw: String = (0..sw.len()).filter(keep).map(|i| sw[i].clone() + "\n").collect();
        std::fs::write(d.join("swift.jsonl"), sw).unwrap();
    });
    assert!(t.contains("differs from the recorded decision"), "{t}");
    assert!(t.contains("has no STOP sample"), "{t}");
    let t = edit("duplicate-row", &|d| {
        let p = d.join("samples.jsonl");
        let text = std::fs::read_to_string(&p).unwrap();
        let first = text.lines().next().unwrap().to_owned();
        std::fs::write(&p, format!("{text}{first}\n")).unwrap();
    });
    assert!(t.contains("repeats row 0"), "{t}");
    let t = edit("gear-image-outside", &|d| {
        let p = d.join("gear_prompts.jsonl");
        let text = std::fs::read_to_string(&p).unwrap();
        let mut v: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
        v["images"][0] = "/etc/passwd".into();
        let rest: String = text.lines().skip(1).map(|l| format!("{l}\n")).collect();
        std::fs::write(&p, format!("{v}\n{rest}")).unwrap();
    });
    assert!(t.contains("leaves the export directory"), "{t}");
    for (key, outside) in [
        ("raw_image", "/etc/hostname"),
        ("clean_image", "../elsewhere/0_clean.png"),
    ] {
        let t = edit(&format!("{key}-outside"), &|d| {
            let p = d.join("samples.jsonl");
            let text = std::fs::read_to_string(&p).unwrap();
            let mut v: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
            v[key] = outside.into();
            let rest: String = text.lines().skip(1).map(|l| format!("{l}\n")).collect();
            std::fs::write(&p, format!("{v}\n{rest}")).unwrap();
        });
        assert!(
            t.contains(&format!("{key} path {outside:?} leaves the export directory")),
            "{t}"
        );
    }
    let t = edit("resized-image", &|d| {
        // a valid PNG of another size in place of the first row's image
        let rows: Vec<serde_json::Value> =
            serde_json::from_slice(&std::fs::read(d.join("sharegpt.json")).unwrap()).unwrap();
        let p = rows[0]["images"][0].as_str().unwrap().to_owned();
        let mut bytes = Vec::new();
        let mut enc = png::Encoder::new(&mut bytes, 12, 5);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.write_header()
            .unwrap()
            .write_image_data(&[90u8; 12 * 5 * 3])
            .unwrap();
        std::fs::write(d.join(&p), bytes).unwrap();
    });
    assert!(t.contains("12x5 px") && t.contains("960x256 px"), "{t}");
    // a blank line is named by number and shifts nothing: no count mismatch, no row compared with
    // the wrong sample
    let t = edit("blank-line", &|d| {
        let p = d.join("samples.jsonl");
        let text = std::fs::read_to_string(&p).unwrap();
        let (first, rest) = text.split_once('\n').unwrap();
        std::fs::write(&p, format!("{first}\n\n{rest}")).unwrap();
    });
    assert!(t.contains("line 2 is blank"), "{t}");
    assert!(t.contains(": 1 failure\n"), "only the blank line fails: {t}");
    // a GEAR anchor's stored valid mask with an entry of 2 (its last byte: the array's last cell)
    let t = edit("gear-mask", &|d| {
        let mut dirs: Vec<_> = std::fs::read_dir(d.join("gear/anchors"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        dirs.sort();
        let p = dirs[0].join("valid.npy");
        let mut bytes = std::fs::read(&p).unwrap();
        *bytes.last_mut().unwrap() = 2;
        std::fs::write(&p, bytes).unwrap();
    });
    assert!(t.contains("gear: anchor") && t.contains("valid"), "{t}");
    // the prompt is compared too: an instruction edited in samples.jsonl no longer matches the formats
    let t = edit("instruction", &|d| {
        let p = d.join("samples.jsonl");
        let mut rows: Vec<serde_json::Value> = std::fs::read_to_string(&p)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        rows[0]["instruction"] = "Go somewhere.".into();
        let out: String = rows.iter().map(|r| r.to_string() + "\n").collect();
        std::fs::write(&p, out).unwrap();
    });
    assert!(
        t.contains("of the conversation differs from samples.jsonl row 0"),
        "{t}"
    );
    // a GEAR set whose prompts file is gone is still audited (its absence is the failure)
    let t = edit("gear-prompts-missing", &|d| {
        std::fs::remove_file(d.join("gear_prompts.jsonl")).unwrap()
    });
    assert!(t.contains("gear_prompts.jsonl"), "{t}");
    // anchor records edited away from their stored maps: the first target-bearing record
    let edit_record = |name: &str, f: &dyn Fn(&mut serde_json::Value)| -> String {
        edit(name, &|d| {
            let p = d.join("gear/anchors.jsonl");
            let text = std::fs::read_to_string(&p).unwrap();
            let mut rows: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
            let r = rows
                .iter_mut()
                .find(|r| !r["gold_cell"].is_null())
                .expect("the fresh build has a target-bearing GEAR anchor");
            f(r);
            let out: Vec<String> = rows.iter().map(|r| r.to_string()).collect();
            std::fs::write(&p, out.join("\n") + "\n").unwrap();
        })
    };
    let t = edit_record("gear-point", &|r| {
        r["gold_action"]["target"]["point"] = serde_json::json!([5000, 5000])
    });
    assert!(t.contains("gold target point [5000, 5000] is outside"), "{t}");
    let t = edit_record("gear-cell-row", &|r| r["gold_cell"]["row"] = 9999.into());
    assert!(t.contains("gold_cell") && t.contains("row: 9999"), "{t}");
    let t = edit_record("gear-cell-q", &|r| {
        let q = r["gold_cell"]["q_u8"].as_u64().unwrap();
        r["gold_cell"]["q_u8"] = ((q + 1) % 256).into();
    });
    assert!(t.contains("does not match the gold action's cell"), "{t}");
    let t = edit_record("gear-valid-cells", &|r| {
        let n = r["valid_cells"].as_u64().unwrap();
        r["valid_cells"] = (n + 1).into();
    });
    assert!(
        t.contains(&"valid_cells = ".to_string()) && t.contains("valid cells"),
        "{t}"
    );
    let t = edit("empty", &|d| std::fs::write(d.join("samples.jsonl"), "").unwrap());
    assert!(t.contains("no samples"), "{t}");
}
