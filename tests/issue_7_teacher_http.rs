//! The data engine's teacher over HTTP (issue 7): an OpenAI-compatible server on loopback rewrites the
//! verbalizer's prose. A rewrite that moves coordinates, swaps tag kinds and invents a second target comes back
//! with the geometry-owned labels enforced; garbage, an invented grounding and a server error are
//! `TeacherStatus::Failed` with a reason, so the sample filter drops them.

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpListener;
use std::sync::{Arc, Mutex};

use gvln_env::data::{
    apply_teacher, FilterReason, HttpTeacher, Mention, SampleFilter, TeacherRequest, TeacherStatus, VerbalFacts,
    Verbalizer,
};
use gvln_env::protocol::{parse_decision, Action, GroundingKind, MotionSummary, Target};
use gvln_env::vlm::HttpVlmClient;

/// A chat-completions server answering `replies` in order (`None` = HTTP 500), recording each request body.
fn serve(replies: Vec<Option<String>>) -> (String, Arc<Mutex<Vec<String>>>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}", listener.local_addr().unwrap());
    let bodies = Arc::new(Mutex::new(Vec::new()));
    let seen = bodies.clone();
    let mut queue: VecDeque<Option<String>> = replies.into();
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(mut stream) = stream else { break };
            let mut reader = BufReader::new(stream.try_clone().unwrap());
            let mut len = 0usize;
            loop {
                let mut line = String::new();
                if reader.read_line(&mut line).unwrap_or(0) == 0 || line == "\r\n" {
                    break;
                }
                if let Some(v) = line.to_ascii_lowercase().strip_prefix("content-length:") {
                    len = v.trim().parse().unwrap();
                }
            }
            let mut body = vec![0u8; len];
            reader.read_exact(&mut body).unwrap();
            seen.lock().unwrap().push(String::from_utf8(body).unwrap());
            let (status, reply) = match queue.pop_front().flatten() {
                Some(text) => (
                    "200 OK",
                    serde_json::json!({
                        "id": "x", "object": "chat.completion",
                        "choices": [{"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}]
                    })
                    .to_string(),
                ),
                None => ("500 Internal Server Error", "{\"error\": \"boom\"}".to_owned()),
            };
            let head = format!(
                "HTTP/1.1 {status}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
                reply.len()
            );
            let _ = stream.write_all(head.as_bytes());
            let _ = stream.write_all(reply.as_bytes());
        }
    });
    (url, bodies)
}

fn facts() -> VerbalFacts {
    VerbalFacts {
        motion: MotionSummary {
            distance_m: 1.2,
            heading_change_rad: 0.5,
            collisions: 0,
        },
        subtasks: vec!["leave the bedroom".into(), "stop by the sofa".into()],
        current_subtask: 1,
        all_complete: false,
        checklist_done: vec![],
        checklist_open: vec!["sofa".into()],
        room: Some("living room".into()),
        mentions: vec![
            Mention {
                label: "sofa".into(),
                point: [610, 540],
                recalled: false,
            },
            Mention {
                label: "lamp".into(),
                point: [300, 300],
                recalled: true,
            },
        ],
        remembered: vec!["lamp".into()],
        action: Action::Move {
            target: Target {
                label: "living room floor".into(),
                point: [520, 900],
            },
        },
    }
}

fn teacher(url: String) -> HttpTeacher {
    let mut c = HttpVlmClient::new(url, "teacher");
    c.retries = 0;
    HttpTeacher::new(Arc::new(c), "http:teacher")
}

#[test]
fn rewrites_keep_the_geometry_owned_labels() {
    let f = facts();
    let draft = Verbalizer.verbalize(&f, 4).unwrap();
    let motion = draft
        .think
        .split_once("History Recall: ")
        .unwrap()
        .1
        .split_once(". ")
        .unwrap()
        .0
        .to_owned()
        + ".";
    let rewrite = format!(
        "<think>History Recall: {motion} The lamp stayed behind me.\nCurrent Perception: The living room opens up; \
         the <prev_obj>SOFA|[10,10]</prev_obj> is ahead and the <obj>lamp|[990,10]</obj> on the left.\n\
         Progress Estimation: The bedroom is behind me; the sofa remains.\nFuture Planning: I will walk onto the \
         <target>carpet|[1,1]</target> of the living room floor.</think>\n{{\"action\": \"STOP\"}}"
    );
    let (url, bodies) = serve(vec![Some(rewrite)]);
    let t = teacher(url);
    let (d, status) = apply_teacher(
        Some(&t),
        &TeacherRequest {
            instruction: "Leave and stop by the sofa.",
            facts: &f,
            draft: &draft,
        },
    );
    assert_eq!(
        status,
        TeacherStatus::Rewritten {
            teacher: "http:teacher".into()
        }
    );
    // The teacher saw the draft (with its tags) and the protocol rules.
    let body: serde_json::Value = serde_json::from_str(&bodies.lock().unwrap()[0]).unwrap();
    assert!(body["messages"][1]["content"].as_str().unwrap().contains(&draft.think));
    // Deterministic action, subtask, kinds and points; exactly one matching <target>.
    let reparsed = parse_decision(&d.to_text()).unwrap();
    assert_eq!(reparsed.action, f.action);
    assert_eq!(reparsed.subtask, "stop by the sofa");
    let tags: Vec<_> = reparsed
        .groundings
        .iter()
        .map(|g| (g.kind, g.label.as_str(), g.point))
        .collect();
    assert_eq!(
        tags,
        vec![
            (GroundingKind::Obj, "sofa", [610, 540]),
            (GroundingKind::PrevObj, "lamp", [300, 300]),
            (GroundingKind::Target, "living room floor", [520, 900]),
        ]
    );
    // And it passes the response filters with the recorded motion.
    SampleFilter::default()
        .check_response(&d.to_text(), Some(&f.motion))
        .unwrap();
}

#[test]
fn garbage_invented_groundings_and_server_errors_fail_with_a_reason() {
    let f = facts();
    let draft = Verbalizer.verbalize(&f, 4).unwrap();
    let invented = draft
        .think
        .replace("<obj>sofa|[610,540]</obj>", "<obj>unicorn|[610,540]</obj>");
    let (url, _) = serve(vec![
        Some("I think we should go left.".into()),
        Some(format!("<think>{invented}</think>")),
        None,
    ]);
    let t = teacher(url);
    let req = TeacherRequest {
        instruction: "Leave and stop by the sofa.",
        facts: &f,
        draft: &draft,
    };
    for want in ["Future Planning", "unicorn", "teacher error"] {
        let (d, status) = apply_teacher(Some(&t), &req);
        match &status {
            TeacherStatus::Failed { reason, .. } => assert!(reason.contains(want), "{reason}"),
            other => panic!("{other:?}"),
        }
        assert!(!status.ok());
        assert_eq!(d, draft, "a failed teacher never changes the sample's labels");
    }
    // The filter's reason for such a sample.
    assert_eq!(FilterReason::TeacherStatus.as_str(), "teacher_status");
}
