//! The HTTP client against a scripted HTTP/1.1 server on 127.0.0.1 (std only; loopback only).

use super::*;
use crate::protocol::{parse_decision, ChatMessage, Role};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::mpsc;
use std::time::Duration;

/// What the server does with the n-th connection.
#[derive(Clone)]
enum Script {
    /// Answer with this status and body.
    Reply(u16, String),
    /// Read the request, then say nothing for this long.
    Hang(Duration),
}

/// A request as the server saw it.
struct Seen {
    request_line: String,
    body: serde_json::Value,
}

/// Starts a server that serves `script` (one entry per connection, the last one repeats); returns its base
/// URL and the channel of requests seen.
fn serve(script: Vec<Script>) -> (String, mpsc::Receiver<Seen>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}", listener.local_addr().unwrap());
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for (i, stream) in listener.incoming().enumerate() {
            let Ok(stream) = stream else { return };
            let step = script[i.min(script.len() - 1)].clone();
            let tx = tx.clone();
            std::thread::spawn(move || handle(stream, step, tx));
        }
    });
    (url, rx)
}

fn handle(mut stream: TcpStream, step: Script, tx: mpsc::Sender<Seen>) {
    let mut reader = BufReader::new(stream.try_clone().unwrap());
    let mut request_line = String::new();
    if reader.read_line(&mut request_line).is_err() {
        return;
    }
    let mut content_length = 0usize;
    loop {
        let mut line = String::new();
        if reader.read_line(&mut line).unwrap_or(0) == 0 || line == "\r\n" {
            break;
        }
        let lower = line.to_ascii_lowercase();
        if let Some(v) = lower.strip_prefix("content-length:") {
            content_length = v.trim().parse().unwrap_or(0);
        }
    }
    let mut body = vec![0u8; content_length];
    if reader.read_exact(&mut body).is_err() {
        return;
    }
    let body = serde_json::from_slice(&body).unwrap_or(serde_json::Value::Null);
    let _ = tx.send(Seen {
        request_line: request_line.trim().to_owned(),
        body,
    });
    match step {
        Script::Hang(d) => std::thread::sleep(d),
        Script::Reply(code, text) => {
            let head = format!(
                "HTTP/1.1 {code} X\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
                text.len()
            );
            let _ = stream.write_all(head.as_bytes());
            let _ = stream.write_all(text.as_bytes());
        }
    }
}

fn completion(content: &str) -> String {
    serde_json::json!({
        "id": "cmpl-1", "object": "chat.completion", "model": "m",
        "choices": [{"index": 0, "message": {"role": "assistant", "content": content}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": 11, "completion_tokens": 7, "total_tokens": 18}
    })
    .to_string()
}

fn client(url: &str) -> HttpVlmClient {
    HttpVlmClient {
        timeout: Duration::from_millis(400),
        retries: 2,
        backoff: Duration::from_millis(5),
        seed: Some(7),
        ..HttpVlmClient::new(url, "qwen-vl")
    }
}

fn messages() -> Vec<ChatMessage> {
    vec![
        ChatMessage::text(Role::System, "sys"),
        ChatMessage::text(Role::User, "hello"),
    ]
}

const DECISION: &str = "<think>I have not moved yet. Done.</think>\n{\"subtask\": \"s\", \"action\": \"STOP\"}";

#[test]
fn posts_an_openai_request_and_returns_the_text() {
    let (url, seen) = serve(vec![Script::Reply(200, completion(DECISION))]);
    let c = client(&format!("{url}/v1/"));
    let reply = c.complete_reply(&messages()).unwrap();
    assert_eq!(reply.text, DECISION);
    assert!(parse_decision(&reply.text).is_ok());
    assert_eq!(reply.finish_reason.as_deref(), Some("stop"));
    assert_eq!((reply.prompt_tokens, reply.completion_tokens), (Some(11), Some(7)));
    let req = seen.recv().unwrap();
    assert_eq!(req.request_line, "POST /v1/chat/completions HTTP/1.1");
    assert_eq!(req.body["model"], "qwen-vl");
    assert_eq!(req.body["max_tokens"], 1024);
    assert_eq!(req.body["temperature"], 0.0);
    assert_eq!(req.body["seed"], 7);
    assert_eq!(req.body["messages"][1]["role"], "user");
    assert_eq!(req.body["messages"][1]["content"], "hello");
}

#[test]
fn malformed_decisions_come_back_as_text() {
    let (url, _seen) = serve(vec![Script::Reply(200, completion("no think block {"))]);
    assert_eq!(client(&url).complete(&messages()).unwrap(), "no think block {");
}

#[test]
fn retries_5xx_then_succeeds() {
    let (url, seen) = serve(vec![
        Script::Reply(500, "boom".into()),
        Script::Reply(200, completion(DECISION)),
    ]);
    assert_eq!(client(&url).complete(&messages()).unwrap(), DECISION);
    assert_eq!(seen.try_iter().count(), 2);
}

#[test]
fn gives_up_after_the_retries() {
    let (url, seen) = serve(vec![Script::Reply(503, "overloaded".into())]);
    let e = client(&url).complete(&messages()).unwrap_err();
    assert_eq!(
        e,
        VlmError::Status {
            attempts: 3,
            code: 503,
            body: "overloaded".into()
        }
    );
    assert_eq!(seen.try_iter().count(), 3);
}

#[test]
fn client_errors_are_not_retried() {
    let (url, seen) = serve(vec![Script::Reply(400, "bad model".into())]);
    let e = client(&url).complete(&messages()).unwrap_err();
    assert_eq!(
        e,
        VlmError::Status {
            attempts: 1,
            code: 400,
            body: "bad model".into()
        }
    );
    assert_eq!(seen.try_iter().count(), 1);
}

#[test]
fn a_hanging_server_times_out() {
    let (url, seen) = serve(vec![Script::Hang(Duration::from_secs(5))]);
    let c = HttpVlmClient {
        retries: 1,
        timeout: Duration::from_millis(200),
        ..client(&url)
    };
    let e = c.complete(&messages()).unwrap_err();
    assert_eq!(
        e,
        VlmError::Timeout {
            attempts: 2,
            timeout_ms: 200
        }
    );
    assert_eq!(seen.try_iter().count(), 2);
}

#[test]
fn refused_connections_are_transport_errors() {
    let port = {
        let l = TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap().port()
    };
    let e = client(&format!("http://127.0.0.1:{port}"))
        .complete(&messages())
        .unwrap_err();
    assert!(matches!(e, VlmError::Transport { attempts: 3, .. }), "{e:?}");
}

#[test]
fn non_completion_bodies_and_bad_configs_are_errors() {
    let (url, _seen) = serve(vec![Script::Reply(200, "<html>".into())]);
    assert!(matches!(
        client(&url).complete(&messages()),
        Err(VlmError::BadResponse { .. })
    ));
    let (url, _seen) = serve(vec![Script::Reply(200, "{\"choices\": []}".into())]);
    assert!(matches!(
        client(&url).complete(&messages()),
        Err(VlmError::BadResponse { .. })
    ));
    // a null content is the model saying nothing: an empty reply (an invalid decision), not an error
    let null = serde_json::json!({"choices": [{"message": {"role": "assistant", "content": null}}]});
    let (url, _seen) = serve(vec![Script::Reply(200, null.to_string())]);
    assert_eq!(client(&url).complete(&messages()).unwrap(), "");
    let parts = serde_json::json!({"choices": [{"message": {"content": [{"type": "text", "text": "a"}, {"type": "text", "text": "b"}]}}]});
    let (url, _seen) = serve(vec![Script::Reply(200, parts.to_string())]);
    assert_eq!(client(&url).complete(&messages()).unwrap(), "ab");
    for bad in [
        HttpVlmClient::new("https://x", "m"),
        HttpVlmClient::new("localhost:8000", "m"),
        HttpVlmClient::new("http://127.0.0.1:99999", "m"),
        HttpVlmClient::new("http://127.0.0.1:0", "m"),
        HttpVlmClient::new("http://127.0.0.1:80a/v1", "m"),
        HttpVlmClient::new("http://:8000", "m"),
        HttpVlmClient::new("http://[::1", "m"),
        HttpVlmClient::new("http://x", " "),
        HttpVlmClient {
            max_tokens: 0,
            ..HttpVlmClient::new("http://x", "m")
        },
        HttpVlmClient {
            temperature: f32::NAN,
            ..HttpVlmClient::new("http://x", "m")
        },
        HttpVlmClient {
            timeout: Duration::ZERO,
            ..HttpVlmClient::new("http://x", "m")
        },
        HttpVlmClient {
            timeout: Duration::from_nanos(999_999),
            ..HttpVlmClient::new("http://x", "m")
        },
        HttpVlmClient {
            timeout: Duration::from_secs(86_401),
            ..HttpVlmClient::new("http://x", "m")
        },
        HttpVlmClient {
            retries: u32::MAX,
            ..HttpVlmClient::new("http://x", "m")
        },
    ] {
        assert!(
            matches!(bad.complete(&messages()), Err(VlmError::Config { .. })),
            "{bad:?}"
        );
    }
}

#[test]
fn timeout_seconds_are_checked_before_they_become_a_duration() {
    // Duration::from_secs_f64 panics on these and rounds the last to zero
    for bad in [f64::NAN, f64::INFINITY, -1.0, 1e30, 1e-30, 0.0] {
        let err = HttpVlmClient::timeout_from_secs(bad).unwrap_err();
        assert!(err.contains("outside"), "{bad}: {err}");
    }
    assert_eq!(HttpVlmClient::timeout_from_secs(0.001), Ok(Duration::from_millis(1)));
    assert_eq!(HttpVlmClient::timeout_from_secs(2.5), Ok(Duration::from_millis(2500)));
    assert_eq!(
        HttpVlmClient::timeout_from_secs(86_400.0),
        Ok(Duration::from_secs(86_400))
    );
}

#[test]
fn well_formed_endpoints_pass_the_check() {
    for ok in [
        "http://127.0.0.1:8000",
        "http://127.0.0.1:8000/v1",
        "http://localhost",
        "http://[::1]:8000/",
        "http://user@host:65535",
    ] {
        HttpVlmClient::new(ok, "m")
            .validate()
            .unwrap_or_else(|e| panic!("{ok}: {e}"));
    }
}
