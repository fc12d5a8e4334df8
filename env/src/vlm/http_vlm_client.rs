//! [`HttpVlmClient`]: an OpenAI-compatible `/v1/chat/completions` client (vLLM, SGLang) over plain HTTP.

use super::vlm_client::VlmClient;
use super::vlm_error::VlmError;
use crate::protocol::ChatMessage;
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// Longest wait between two attempts.
const MAX_BACKOFF: Duration = Duration::from_secs(8);
/// Shortest and longest per-attempt timeouts [`HttpVlmClient::validate`] accepts.
pub const TIMEOUT_RANGE: std::ops::RangeInclusive<Duration> = Duration::from_millis(1)..=Duration::from_secs(86_400);
/// Most retries [`HttpVlmClient::validate`] accepts (each may wait up to 8 s before it starts).
pub const MAX_RETRIES: u32 = 100;
/// How much of an error body is kept in messages, bytes.
const BODY_PREFIX_BYTES: usize = 300;

/// One reply with the metadata servers report.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct VlmReply {
    /// `choices[0].message.content` (text parts concatenated when the server returns parts).
    pub text: String,
    /// `choices[0].finish_reason` (`stop`, `length`, ...), if reported.
    pub finish_reason: Option<String>,
    /// `usage.prompt_tokens`, if reported.
    pub prompt_tokens: Option<u64>,
    /// `usage.completion_tokens`, if reported.
    pub completion_tokens: Option<u64>,
}

/// An OpenAI-compatible chat-completions client. Each call POSTs `{endpoint}/v1/chat/completions` with
/// `{"model", "messages", "temperature", "max_tokens", "n": 1}` (and `"seed"` when set) and returns the
/// reply text. Connection errors, timeouts, HTTP 5xx and 429 are retried `retries` times, waiting
/// `backoff`, then twice that, ... (at most 8 s); other 4xx fail at once. Plain `http://` only (the crate is
/// built without a TLS backend; serve the model locally or through a tunnel).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HttpVlmClient {
    /// Server base URL, e.g. `http://127.0.0.1:8000` (a trailing `/v1` or `/` is accepted).
    pub endpoint: String,
    /// The served model name.
    pub model: String,
    /// Per-attempt timeout for the whole request (connect, send, response).
    pub timeout: Duration,
    /// Retries after the first attempt.
    pub retries: u32,
    /// Wait before the first retry; doubles each retry.
    pub backoff: Duration,
    /// Sampling temperature (>= 0).
    pub temperature: f32,
    /// Most tokens to generate (> 0).
    pub max_tokens: u32,
    /// Server-side sampling seed, if any (vLLM and SGLang honour it).
    pub seed: Option<u64>,
}

impl HttpVlmClient {
    /// A client with defaults: 120 s timeout, 3 retries from 0.5 s backoff, temperature 0, 1024 tokens.
    pub fn new(endpoint: impl Into<String>, model: impl Into<String>) -> Self {
        Self {
            endpoint: endpoint.into(),
            model: model.into(),
            timeout: Duration::from_secs(120),
            retries: 3,
            backoff: Duration::from_millis(500),
            temperature: 0.0,
            max_tokens: 1024,
            seed: None,
        }
    }

    /// Checks the settings; [`Self::complete_reply`] calls it first.
    pub fn validate(&self) -> Result<(), VlmError> {
        let bad = |field, reason: &str| {
            Err(VlmError::Config {
                field,
                reason: reason.to_owned(),
            })
        };
        if self.endpoint.starts_with("https://") {
            return bad(
                "endpoint",
                "uses https, but the client is built without TLS: use http://",
            );
        }
        let Some(rest) = self.endpoint.strip_prefix("http://") else {
            return bad("endpoint", "must be an http:// URL such as http://127.0.0.1:8000");
        };
        // host and port are checked here: a bad port would otherwise surface as "connection refused"
        let authority = rest.split(['/', '?', '#']).next().unwrap_or_default();
        let host_port = authority.rsplit('@').next().unwrap_or_default();
        let (host, port) = match host_port.strip_prefix('[') {
            Some(v6) => match v6.split_once(']') {
                Some((h, tail)) => (h, tail.strip_prefix(':')),
                None => ("", None),
            },
            None => match host_port.rsplit_once(':') {
                Some((h, p)) => (h, Some(p)),
                None => (host_port, None),
            },
        };
        if host.is_empty() {
            return bad(
                "endpoint",
                "has no host: use an http:// URL such as http://127.0.0.1:8000",
            );
        }
        if let Some(p) = port {
            if !p.parse::<u16>().is_ok_and(|p| p > 0) {
                return bad("endpoint", &format!("port {p:?} is not a number in 1..=65535"));
            }
        }
        if self.model.trim().is_empty() {
            return bad("model", "is empty");
        }
        if !TIMEOUT_RANGE.contains(&self.timeout) {
            return bad(
                "timeout",
                &format!(
                    "{:?} is outside {:?}..={:?}",
                    self.timeout,
                    TIMEOUT_RANGE.start(),
                    TIMEOUT_RANGE.end()
                ),
            );
        }
        if self.retries > MAX_RETRIES {
            return bad("retries", &format!("{} is more than {MAX_RETRIES}", self.retries));
        }
        if !self.temperature.is_finite() || self.temperature < 0.0 {
            return bad("temperature", "must be finite and >= 0");
        }
        if self.max_tokens == 0 {
            return bad("max_tokens", "must be > 0");
        }
        Ok(())
    }

    /// A timeout of `seconds`, checked against [`TIMEOUT_RANGE`] before it becomes a [`Duration`] (which
    /// panics on NaN, infinity or overflow and rounds below a nanosecond to zero).
    pub fn timeout_from_secs(seconds: f64) -> Result<Duration, String> {
        let (lo, hi) = (TIMEOUT_RANGE.start().as_secs_f64(), TIMEOUT_RANGE.end().as_secs_f64());
        if seconds.is_finite() && (lo..=hi).contains(&seconds) {
            Ok(Duration::from_secs_f64(seconds))
        } else {
            Err(format!("{seconds} s is outside [{lo}, {hi}] s"))
        }
    }

    /// The full URL posted to.
    pub fn url(&self) -> String {
        let base = self.endpoint.trim_end_matches('/');
        let base = base.strip_suffix("/v1").unwrap_or(base);
        format!("{base}/v1/chat/completions")
    }

    /// The JSON request body for `messages`.
    pub fn request_body(&self, messages: &[ChatMessage]) -> serde_json::Value {
        let mut body = serde_json::json!({
            "model": self.model,
            "messages": messages,
            "temperature": self.temperature,
            "max_tokens": self.max_tokens,
            "n": 1,
        });
        if let Some(seed) = self.seed {
            body["seed"] = seed.into();
        }
        body
    }

    /// Sends `messages` and returns the reply with its metadata (retry policy in the type docs).
    pub fn complete_reply(&self, messages: &[ChatMessage]) -> Result<VlmReply, VlmError> {
        self.validate()?;
        let body = serde_json::to_string(&self.request_body(messages)).map_err(|e| VlmError::Config {
            field: "messages",
            reason: e.to_string(),
        })?;
        let config = ureq::Agent::config_builder()
            .timeout_global(Some(self.timeout))
            .http_status_as_error(false)
            .build();
        let agent: ureq::Agent = config.into();
        let url = self.url();
        let mut wait = self.backoff;
        let mut attempt = 0u32;
        loop {
            attempt += 1;
            let outcome = self.attempt(&agent, &url, &body, attempt);
            match outcome {
                Attempt::Done(result) => return result,
                Attempt::Retry(err) if attempt > self.retries => return Err(err),
                Attempt::Retry(_) => {
                    std::thread::sleep(wait);
                    wait = (wait * 2).min(MAX_BACKOFF);
                }
            }
        }
    }

    fn attempt(&self, agent: &ureq::Agent, url: &str, body: &str, attempts: u32) -> Attempt {
        let sent = agent.post(url).header("Content-Type", "application/json").send(body);
        let mut response = match sent {
            Ok(r) => r,
            Err(e) => return Attempt::Retry(self.transport_error(e, attempts)),
        };
        let code = response.status().as_u16();
        let text = match response.body_mut().read_to_string() {
            Ok(t) => t,
            Err(e) => return Attempt::Retry(self.transport_error(e, attempts)),
        };
        if code == 429 || (500..600).contains(&code) {
            return Attempt::Retry(VlmError::Status {
                attempts,
                code,
                body: prefix(&text),
            });
        }
        if !(200..300).contains(&code) {
            return Attempt::Done(Err(VlmError::Status {
                attempts,
                code,
                body: prefix(&text),
            }));
        }
        Attempt::Done(parse_reply(&text))
    }

    fn transport_error(&self, e: ureq::Error, attempts: u32) -> VlmError {
        match e {
            ureq::Error::Timeout(_) => VlmError::Timeout {
                attempts,
                timeout_ms: self.timeout.as_millis(),
            },
            ureq::Error::Io(io)
                if matches!(io.kind(), std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock) =>
            {
                VlmError::Timeout {
                    attempts,
                    timeout_ms: self.timeout.as_millis(),
                }
            }
            other => VlmError::Transport {
                attempts,
                message: other.to_string(),
            },
        }
    }
}

impl VlmClient for HttpVlmClient {
    fn complete(&self, messages: &[ChatMessage]) -> Result<String, VlmError> {
        self.complete_reply(messages).map(|r| r.text)
    }
}

enum Attempt {
    Done(Result<VlmReply, VlmError>),
    Retry(VlmError),
}

fn prefix(s: &str) -> String {
    let mut end = s.len().min(BODY_PREFIX_BYTES);
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    s[..end].to_owned()
}

/// Reads a chat-completions response body.
fn parse_reply(body: &str) -> Result<VlmReply, VlmError> {
    let bad = |reason: &str| VlmError::BadResponse {
        reason: reason.to_owned(),
        body: prefix(body),
    };
    let v: serde_json::Value = serde_json::from_str(body).map_err(|e| bad(&format!("not JSON ({e})")))?;
    let choice = v
        .get("choices")
        .and_then(|c| c.get(0))
        .ok_or_else(|| bad("no choices[0]"))?;
    let content = choice
        .get("message")
        .and_then(|m| m.get("content"))
        .ok_or_else(|| bad("no message.content"))?;
    let text = match content {
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Array(parts) => parts
            .iter()
            .filter(|p| p.get("type").and_then(|t| t.as_str()) == Some("text"))
            .filter_map(|p| p.get("text").and_then(|t| t.as_str()))
            .collect(),
        // null: the model produced no text (e.g. all of it went to a reasoning or tool-call field);
        // an empty reply, which the caller counts as an invalid decision
        serde_json::Value::Null => String::new(),
        _ => return Err(bad("message.content is neither a string nor a list of parts")),
    };
    let usage = |k: &str| v.get("usage").and_then(|u| u.get(k)).and_then(|n| n.as_u64());
    Ok(VlmReply {
        text,
        finish_reason: choice.get("finish_reason").and_then(|f| f.as_str()).map(str::to_owned),
        prompt_tokens: usage("prompt_tokens"),
        completion_tokens: usage("completion_tokens"),
    })
}
