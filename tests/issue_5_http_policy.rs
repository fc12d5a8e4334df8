//! `--policy http` end to end (issue 5): a local OpenAI-compatible server answers with the texts the
//! pixel oracle wrote for the same episodes, so the HTTP policy must reproduce the oracle's
//! trajectories and metrics exactly, with every image sent as a base64 PNG. A server that answers
//! garbage yields invalid decisions, not crashes.

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpListener;
use std::sync::{Arc, Mutex};

use gvln_env::episode::{Episode, InstructionStyle};
use gvln_env::eval::{EvalConfig, Evaluator};
use gvln_env::policy::{
    DecisionInput, DecisionPolicy, DecisionPolicyFactory, DecisionReply, HttpPolicyFactory, PixelOracleFactory,
};
use gvln_env::task::{EpisodeGenConfig, EpisodeGenerator, Split};
use gvln_env::vlm::HttpVlmClient;
use gvln_sim::robot::AgentConfig;

/// Wraps the pixel oracle and records the protocol text of every decision it makes.
struct Recording {
    inner: PixelOracleFactory,
    texts: Arc<Mutex<Vec<String>>>,
}

struct RecordingPolicy {
    inner: Box<dyn DecisionPolicy>,
    texts: Arc<Mutex<Vec<String>>>,
}

impl DecisionPolicy for RecordingPolicy {
    fn decide(&mut self, input: &DecisionInput) -> gvln_env::Result<DecisionReply> {
        let text = match self.inner.decide(input)? {
            DecisionReply::Text(t) => t,
            DecisionReply::Structured(d) => d.to_text(),
        };
        self.texts.lock().unwrap().push(text.clone());
        Ok(DecisionReply::Text(text))
    }
}

impl DecisionPolicyFactory for Recording {
    fn name(&self) -> String {
        "recording".into()
    }
    fn make(&self, ep: &Episode, agent: &AgentConfig, seed: u64) -> gvln_env::Result<Box<dyn DecisionPolicy>> {
        Ok(Box::new(RecordingPolicy {
            inner: self.inner.make(ep, agent, seed)?,
            texts: self.texts.clone(),
        }))
    }
}

/// A one-connection-at-a-time chat-completions server on loopback that answers `replies` in order
/// and records how many PNG images each request carried.
fn serve(replies: Vec<String>) -> (String, Arc<Mutex<Vec<usize>>>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}", listener.local_addr().unwrap());
    let images = Arc::new(Mutex::new(Vec::new()));
    let seen = images.clone();
    let mut queue: VecDeque<String> = replies.into();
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
            let body = String::from_utf8(body).unwrap();
            seen.lock()
                .unwrap()
                .push(body.matches("data:image/png;base64,").count());
            let text = queue.pop_front().unwrap_or_else(|| "no more replies".into());
            let reply = serde_json::json!({
                "id": "x", "object": "chat.completion",
                "choices": [{"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}]
            })
            .to_string();
            let head = format!(
                "HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
                reply.len()
            );
            stream.write_all(head.as_bytes()).unwrap();
            stream.write_all(reply.as_bytes()).unwrap();
        }
    });
    (url, images)
}

fn one_thread<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn http_policy_replaying_oracle_text_reproduces_the_oracle() {
    let gen = EpisodeGenerator::new(EpisodeGenConfig {
        episodes_per_house: 2,
        ..Default::default()
    })
    .unwrap();
    let set = gen.generate(Split::ValUnseen, 2, InstructionStyle::R2r, 5).unwrap();
    let ev = Evaluator::new(EvalConfig::default()).unwrap();
    let texts = Arc::new(Mutex::new(Vec::new()));
    let oracle = one_thread(|| {
        ev.run_decisions(
            &set,
            &Recording {
                inner: PixelOracleFactory::default(),
                texts: texts.clone(),
            },
            None,
        )
        .unwrap()
    });
    let texts = texts.lock().unwrap().clone();
    assert!(texts.len() >= 4, "the oracle made only {} decisions", texts.len());

    let (url, images) = serve(texts.clone());
    let client = HttpVlmClient::new(url, "replay");
    let http = one_thread(|| {
        ev.run_decisions(&set, &HttpPolicyFactory::new(Arc::new(client), "http:replay"), None)
            .unwrap()
    });
    for (a, b) in oracle.records.iter().zip(&http.records) {
        assert_eq!(
            a.positions_m, b.positions_m,
            "episode {}: trajectories differ",
            a.episode_id
        );
        assert_eq!(a.metrics, b.metrics);
    }
    let images = images.lock().unwrap().clone();
    assert_eq!(images.len(), texts.len(), "one request per decision");
    // the first decision of an episode carries only the current image; later ones add context images
    assert!(images.iter().all(|&n| (1..=4).contains(&n)), "{images:?}");
    assert!(images.iter().any(|&n| n > 1), "context images were never sent");
}

#[test]
fn garbage_replies_are_invalid_decisions_not_crashes() {
    let gen = EpisodeGenerator::new(EpisodeGenConfig {
        episodes_per_house: 1,
        ..Default::default()
    })
    .unwrap();
    let set = gen.generate(Split::ValUnseen, 1, InstructionStyle::R2r, 6).unwrap();
    let ev = Evaluator::new(EvalConfig {
        max_steps: 12,
        ..Default::default()
    })
    .unwrap();
    let (url, _) = serve(vec!["I think we should go left.".into(); 20]);
    let report = ev
        .run_decisions(
            &set,
            &HttpPolicyFactory::new(Arc::new(HttpVlmClient::new(url, "junk")), "http:junk"),
            None,
        )
        .unwrap();
    let r = &report.records[0];
    assert!(!r.metrics.success && r.invalid_decisions >= 1, "{r:?}");
}

/// The pixel oracle with every `<obj>` label corrupted: its actions stay right, its groundings
/// become wrong, and the diagnostics must say exactly that.
struct Mislabel(PixelOracleFactory);

struct MislabelPolicy(Box<dyn DecisionPolicy>);

impl DecisionPolicy for MislabelPolicy {
    fn decide(&mut self, input: &DecisionInput) -> gvln_env::Result<DecisionReply> {
        let text = match self.0.decide(input)? {
            DecisionReply::Text(t) => t,
            DecisionReply::Structured(d) => d.to_text(),
        };
        Ok(DecisionReply::Text(text.replace("<obj>", "<obj>unicorn ")))
    }
}

impl DecisionPolicyFactory for Mislabel {
    fn name(&self) -> String {
        "mislabel".into()
    }
    fn make(&self, ep: &Episode, agent: &AgentConfig, seed: u64) -> gvln_env::Result<Box<dyn DecisionPolicy>> {
        Ok(Box::new(MislabelPolicy(self.0.make(ep, agent, seed)?)))
    }
}

#[test]
fn grounding_diagnostics_separate_right_actions_from_wrong_groundings() {
    let gen = EpisodeGenerator::new(EpisodeGenConfig {
        episodes_per_house: 2,
        ..Default::default()
    })
    .unwrap();
    let set = gen.generate(Split::ValUnseen, 2, InstructionStyle::R2r, 7).unwrap();
    let ev = Evaluator::new(EvalConfig::default()).unwrap();
    let good = ev
        .run_decisions(&set, &PixelOracleFactory::default(), None)
        .unwrap()
        .grounding
        .unwrap();
    let bad = ev
        .run_decisions(&set, &Mislabel(PixelOracleFactory::default()), None)
        .unwrap()
        .grounding
        .unwrap();
    // the oracle's tags sit on instances of their label (checked against the instance buffer)
    assert_eq!(good.precision, Some(1.0), "{good:?}");
    assert_eq!(good.action_accuracy, Some(1.0));
    assert_eq!(good.hit_at_10, Some(1.0));
    // mislabelled <obj> tags are wrong (a trajectory identical to the oracle's: same actions)
    assert!(bad.precision.unwrap() < 1.0, "{bad:?}");
    assert_eq!(bad.action_accuracy, Some(1.0));
    assert!(bad.action_accuracy_misgrounded.is_some());
}
