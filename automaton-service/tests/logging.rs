//! What the service writes to its log about oversized requests: a line, not the request.
//! Alone in its test binary, since it installs the process's global log subscriber.

use std::io::Write;
use std::sync::{Arc, Mutex};

use automaton_service::service::{Engine, Mode, QueryKind, ServiceConfig};

#[test]
fn a_formula_over_the_size_limits_is_refused_and_logged_short() {
    #[derive(Clone, Default)]
    struct Captured(Arc<Mutex<Vec<u8>>>);
    impl Write for Captured {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().expect("log buffer").extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    impl<'a> tracing_subscriber::fmt::MakeWriter<'a> for Captured {
        type Writer = Captured;
        fn make_writer(&'a self) -> Captured {
            self.clone()
        }
    }
    let log = Captured::default();
    let subscriber = tracing_subscriber::fmt()
        .with_writer(log.clone())
        .with_ansi(false)
        .with_max_level(tracing::Level::DEBUG)
        .finish();
    tracing::subscriber::set_global_default(subscriber).expect("the only subscriber");
    let engine = Engine::new(ServiceConfig::default());
    let error = |body: String| {
        let answer = engine.answer(QueryKind::Ldba, Mode::Json, body.as_bytes());
        assert!(!answer.ok);
        let v: serde_json::Value = serde_json::from_slice(&answer.payload).expect("JSON");
        v["error"].as_str().expect("an error").to_string()
    };
    // 1.5 MB: within the payload limit, over the parser's 1 MiB, so it is decoded, logged
    // and refused by the parser. 10 MB: over the payload limit, refused before decoding.
    let mid = "a & ".repeat(384 * 1024) + "a";
    let huge = "a | ".repeat(2_621_440) + "a";
    let mid_error = error(serde_json::json!({ "formula": mid }).to_string());
    assert!(
        mid_error.contains("input longer than 1048576 bytes"),
        "{mid_error}"
    );
    let huge_error = error(serde_json::json!({ "formula": huge }).to_string());
    assert!(
        huge_error
            .starts_with("bad request: the payload of 10485775 bytes exceeds the limit of 2 MB"),
        "{huge_error}"
    );
    let text = String::from_utf8(log.0.lock().expect("log").clone()).expect("utf-8 log");
    assert!(
        text.contains("(1572865 bytes)"),
        "the formula is abbreviated: {text}"
    );
    assert!(
        text.contains("refused a request larger than 2 MB"),
        "{text}"
    );
    assert!(text.len() < 8 * 1024, "{} bytes of log", text.len());
}
