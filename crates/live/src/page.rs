//! The operator's page: a small HTTP server on the local machine that shows the current view
//! coloured by class, each object's label and confidence, the one instruction now and the
//! buttons to answer it, and the [`Operator`] that waits for those answers.
//!
//! Routes: `GET /` the page; `GET /state` everything it shows, as JSON; `GET /view.png` the
//! latest picture; `POST /answer` with `{"instruction": ID, "answer": "done" | "could_not" |
//! "not_what_i_see", "note": "..."}`. A script or a robot can use the same routes.

use std::io::Read;
use std::net::SocketAddr;
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use gpsort_sort::live::{Answer, Instruction, Operator, Status};
use gpsort_sort::perception::BoxError;
use gpsort_sort::{Detection, Summary};
use serde::{Deserialize, Serialize};

const PAGE: &str = include_str!("operator.html");

/// One object of the current view, as the page lists it.
#[derive(Clone, Debug, Serialize)]
pub struct ObjectRow {
    /// Its number in the picture (its detection's index in this view).
    pub number: usize,
    /// The class it is called, or "unknown".
    pub label: String,
    /// The probability of its most probable class.
    pub confidence: f64,
    /// Its novelty figure (above 1: unknown).
    pub novelty: Option<f64>,
    /// Points in view.
    pub points: usize,
}

impl ObjectRow {
    /// The page's row of one object, by the rule every output follows
    /// ([`Detection::summary`](gpsort_sort::Detection::summary)); an object called unknown
    /// shows what it is most like, and no confidence.
    pub fn of(s: &Summary) -> Self {
        ObjectRow {
            number: s.id,
            label: s.name(),
            confidence: if s.is_called() { s.probability } else { 0.0 },
            novelty: s.novelty,
            points: s.points,
        }
    }

    /// The rows of every detection of a view, numbered as in its picture.
    pub fn all(detections: &[Detection], classes: &[String]) -> Vec<Self> {
        gpsort_sort::summaries(detections, classes)
            .iter()
            .map(ObjectRow::of)
            .collect()
    }
}

/// Everything the page shows.
#[derive(Clone, Debug, Default, Serialize)]
struct PageState {
    goal: String,
    status: Option<Status>,
    instruction: Option<Instruction>,
    picture: u64,
    objects: Vec<ObjectRow>,
    history: Vec<String>,
    finished: Option<serde_json::Value>,
}

#[derive(Default)]
struct Shared {
    state: PageState,
    png: Option<Arc<Vec<u8>>>,
    answer: Option<(u64, Answer)>,
    /// Whether anyone has looked at the page, and whether they have seen the summary.
    looked: bool,
    saw_summary: bool,
}

/// The running page.
pub struct Page {
    shared: Arc<(Mutex<Shared>, Condvar)>,
    server: Arc<tiny_http::Server>,
    thread: Option<JoinHandle<()>>,
    addr: SocketAddr,
}

#[derive(Deserialize)]
struct AnswerBody {
    instruction: u64,
    answer: String,
    #[serde(default)]
    note: String,
}

impl Page {
    /// Serve the page on `addr` (port 0: any free port), showing `goal`.
    pub fn start(addr: &str, goal: String) -> Result<Page, crate::Error> {
        let failed = |why: String| crate::Error::Page {
            addr: addr.to_string(),
            why,
        };
        let server = tiny_http::Server::http(addr).map_err(|e| failed(e.to_string()))?;
        let bound = server
            .server_addr()
            .to_ip()
            .ok_or_else(|| failed("not an IP address".into()))?;
        let server = Arc::new(server);
        let shared = Arc::new((
            Mutex::new(Shared {
                state: PageState {
                    goal,
                    ..PageState::default()
                },
                ..Shared::default()
            }),
            Condvar::new(),
        ));
        let thread = {
            let (server, shared) = (server.clone(), shared.clone());
            std::thread::Builder::new()
                .name("operator-page".into())
                .spawn(move || serve(&server, &shared))
                .map_err(|e| failed(format!("starting its thread: {e}")))?
        };
        Ok(Page {
            shared,
            server,
            thread: Some(thread),
            addr: bound,
        })
    }

    /// Where the page is.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Show a new picture and its objects.
    pub fn show_view(&self, png: Vec<u8>, objects: Vec<ObjectRow>) {
        let mut s = self.shared.0.lock().expect("page lock");
        s.png = Some(Arc::new(png));
        s.state.picture += 1;
        s.state.objects = objects;
    }

    /// Show the run's summary: the loop is over.
    pub fn finish(&self, summary: serde_json::Value) {
        let mut s = self.shared.0.lock().expect("page lock");
        s.state.instruction = None;
        s.state.status = None;
        s.state.finished = Some(summary);
    }

    /// Keep the page up until whoever follows it has seen the summary, at most `max` (not at
    /// all when nobody ever opened it).
    pub fn linger(&self, max: Duration) {
        let until = Instant::now() + max;
        while Instant::now() < until {
            {
                let s = self.shared.0.lock().expect("page lock");
                if !s.looked || s.saw_summary {
                    return;
                }
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Show an instruction someone else (a robot) carries out: the page only follows.
    pub fn show_instruction(&self, instruction: &Instruction) {
        let mut s = self.shared.0.lock().expect("page lock");
        s.state.status = None;
        s.state.instruction = Some(instruction.clone());
    }

    /// Record how an instruction shown with [`Page::show_instruction`] went.
    pub fn record_answer(&self, instruction: &Instruction, answer: Option<&Answer>) {
        let mut s = self.shared.0.lock().expect("page lock");
        s.state.instruction = None;
        s.state.history.push(format!(
            "{}. {} — {}",
            instruction.id,
            instruction.text,
            said(answer)
        ));
    }

    /// The operator that answers through this page; waiting for an answer ends (as
    /// "no answer") when `stop` is set.
    pub fn operator(&self, stop: Option<&'static std::sync::atomic::AtomicBool>) -> PageOperator {
        PageOperator {
            shared: self.shared.clone(),
            stop,
        }
    }
}

impl Drop for Page {
    fn drop(&mut self) {
        self.server.unblock();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The person at the page.
pub struct PageOperator {
    shared: Arc<(Mutex<Shared>, Condvar)>,
    stop: Option<&'static std::sync::atomic::AtomicBool>,
}

impl Operator for PageOperator {
    fn status(&mut self, status: &Status) {
        let mut s = self.shared.0.lock().expect("page lock");
        s.state.status = Some(status.clone());
    }

    fn instruct(
        &mut self,
        instruction: &Instruction,
        timeout: Option<Duration>,
    ) -> Result<Option<Answer>, BoxError> {
        let (lock, answered) = &*self.shared;
        let mut s = lock.lock().expect("page lock");
        s.state.status = None;
        s.state.instruction = Some(instruction.clone());
        s.answer = None;
        let until = timeout.map(|t| Instant::now() + t);
        let answer = loop {
            if let Some((id, a)) = s.answer.take()
                && id == instruction.id
            {
                break Some(a);
            }
            if self
                .stop
                .is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed))
            {
                break None;
            }
            // Wake now and then to notice a stop.
            let now = Instant::now();
            let wake = now + Duration::from_millis(250);
            let wake = until.map_or(wake, |u| u.min(wake));
            if until.is_some_and(|u| now >= u) {
                break None;
            }
            s = answered
                .wait_timeout(s, wake.saturating_duration_since(now))
                .expect("page lock")
                .0;
        };
        s.state.instruction = None;
        s.state.history.push(format!(
            "{}. {} — {}",
            instruction.id,
            instruction.text,
            said(answer.as_ref())
        ));
        Ok(answer)
    }
}

fn said(answer: Option<&Answer>) -> String {
    match answer {
        Some(Answer::Done) => "done".to_string(),
        Some(Answer::DoneFallen(n)) => format!("done, it fell over ({n})"),
        Some(Answer::CouldNot(n)) => format!("could not ({n})"),
        Some(Answer::NotWhatISee(n)) => format!("not what I see ({n})"),
        None => "no answer".to_string(),
    }
}

fn serve(server: &tiny_http::Server, shared: &(Mutex<Shared>, Condvar)) {
    for mut request in server.incoming_requests() {
        let response = respond(&mut request, shared);
        if let Err(e) = request.respond(response) {
            tracing::debug!("operator page: {e}");
        }
    }
}

type Response = tiny_http::Response<std::io::Cursor<Vec<u8>>>;

fn respond(request: &mut tiny_http::Request, shared: &(Mutex<Shared>, Condvar)) -> Response {
    let path = request.url().split('?').next().unwrap_or("/").to_string();
    match (request.method(), path.as_str()) {
        (tiny_http::Method::Get, "/") => with_type(
            tiny_http::Response::from_string(PAGE),
            "text/html; charset=utf-8",
        ),
        (tiny_http::Method::Get, "/state") => {
            let mut s = shared.0.lock().expect("page lock");
            s.looked = true;
            s.saw_summary |= s.state.finished.is_some();
            json(200, &s.state)
        }
        (tiny_http::Method::Get, "/view.png") => {
            let png = shared.0.lock().expect("page lock").png.clone();
            match png {
                Some(p) => with_type(tiny_http::Response::from_data(p.to_vec()), "image/png"),
                None => json(404, &serde_json::json!({"error": "no picture yet"})),
            }
        }
        (tiny_http::Method::Post, "/answer") => {
            let mut body = String::new();
            if request
                .as_reader()
                .take(64 * 1024)
                .read_to_string(&mut body)
                .is_err()
            {
                return json(400, &serde_json::json!({"error": "unreadable body"}));
            }
            answer(&body, shared)
        }
        _ => json(
            404,
            &serde_json::json!({"error": format!("no route {path}")}),
        ),
    }
}

/// Take an answer to the open instruction; anything else is refused with why.
fn answer(body: &str, shared: &(Mutex<Shared>, Condvar)) -> Response {
    let parsed: AnswerBody = match serde_json::from_str(body) {
        Ok(b) => b,
        Err(e) => {
            return json(
                400,
                &serde_json::json!({"error": format!("bad answer: {e}")}),
            );
        }
    };
    let answer = match parsed.answer.as_str() {
        "done" => Answer::Done,
        "done_fallen" => Answer::DoneFallen(parsed.note),
        "could_not" => Answer::CouldNot(parsed.note),
        "not_what_i_see" => Answer::NotWhatISee(parsed.note),
        other => {
            return json(
                400,
                &serde_json::json!({"error": format!(
                    "answer {other:?}: say done, done_fallen, could_not or not_what_i_see"
                )}),
            );
        }
    };
    let (lock, answered) = shared;
    let mut s = lock.lock().expect("page lock");
    let open = s.state.instruction.as_ref().map(|i| i.id);
    if open != Some(parsed.instruction) || s.answer.is_some() {
        return json(
            409,
            &serde_json::json!({"error": format!(
                "instruction {} is not open (open: {})",
                parsed.instruction,
                open.map_or("none".to_string(), |i| i.to_string())
            )}),
        );
    }
    s.answer = Some((parsed.instruction, answer));
    answered.notify_all();
    json(200, &serde_json::json!({"ok": true}))
}

fn json(code: u16, value: &impl Serialize) -> Response {
    let body = serde_json::to_vec(value).unwrap_or_default();
    with_type(
        tiny_http::Response::from_data(body).with_status_code(code),
        "application/json",
    )
}

fn with_type(r: Response, content_type: &str) -> Response {
    r.with_header(
        tiny_http::Header::from_bytes("Content-Type", content_type).expect("valid header"),
    )
    .with_header(tiny_http::Header::from_bytes("Cache-Control", "no-store").expect("valid header"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use gpsort_sort::live::Action;

    #[test]
    fn a_row_shows_the_class_called_or_what_an_unknown_object_is_most_like() {
        let classes: Vec<String> = ["bottle", "mug"].map(String::from).to_vec();
        let detection = |proba: Vec<f64>, novelty: f64| Detection {
            pixels: vec![1, 2, 3, 4],
            centroid: [0.0, 0.0, 1.0],
            belief: gpsort_sort::Belief {
                novelty: Some(novelty),
                ..gpsort_sort::Belief::new(proba, None)
            },
            clearance: 0.1,
        };
        let rows = ObjectRow::all(
            &[
                detection(vec![0.1, 0.9], 0.5),
                detection(vec![0.7, 0.3], 1.4),
            ],
            &classes,
        );
        assert_eq!((rows[0].number, rows[0].label.as_str()), (1, "mug"));
        assert!((rows[0].confidence - 0.9).abs() < 1e-12);
        assert_eq!(rows[1].label, "unknown (most like bottle)");
        assert_eq!(
            (rows[1].confidence, rows[1].novelty, rows[1].points),
            (0.0, Some(1.4), 4)
        );
    }

    fn instruction(id: u64) -> Instruction {
        Instruction {
            id,
            step: 1,
            action: Action::Move,
            text: "move the unsure object #1 somewhere clear".into(),
            track: 1,
            label: None,
            best: ("mug".into(), 0.41),
            novelty: Some(0.8),
            centroid: [0.0, 0.0, 1.0],
            bbox: None,
            points: 10,
            pixels: Vec::new(),
            reason: "unsure".into(),
        }
    }

    /// POST `body` to the page's /answer; the status code and the reply's body.
    fn post(page: &Page, body: &str) -> (u16, String) {
        use std::io::Write;
        let mut s = std::net::TcpStream::connect(page.addr()).unwrap();
        write!(
            s,
            "POST /answer HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
             Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
            body.len()
        )
        .unwrap();
        let mut reply = String::new();
        s.read_to_string(&mut reply).unwrap();
        let code = reply.split(' ').nth(1).unwrap().parse().unwrap();
        let body = reply.split("\r\n\r\n").nth(1).unwrap_or("").to_string();
        (code, body)
    }

    #[test]
    fn the_operator_gets_only_a_well_formed_answer_to_the_open_instruction() {
        let page = Page::start("127.0.0.1:0", "* -> bin 1".into()).unwrap();
        let mut operator = page.operator(None);
        // No instruction open yet: every answer is refused.
        let (code, body) = post(&page, r#"{"instruction": 7, "answer": "done"}"#);
        assert_eq!(code, 409, "{body}");
        assert!(body.contains("open: none"), "{body}");
        std::thread::scope(|scope| {
            let waiting =
                scope.spawn(|| operator.instruct(&instruction(7), Some(Duration::from_secs(20))));
            // Wait until the page shows instruction 7.
            let until = Instant::now() + Duration::from_secs(10);
            while page.shared.0.lock().unwrap().state.instruction.is_none() {
                assert!(Instant::now() < until, "the instruction never showed");
                std::thread::sleep(Duration::from_millis(10));
            }
            for (bad, want) in [
                (r#"{"instruction": 6, "answer": "done"}"#, 409),
                (r#"{"instruction": 7, "answer": "maybe"}"#, 400),
                ("not json", 400),
            ] {
                let (code, body) = post(&page, bad);
                assert_eq!(code, want, "{bad}: {body}");
            }
            let (code, body) = post(
                &page,
                r#"{"instruction": 7, "answer": "could_not", "note": "it is glued down"}"#,
            );
            assert_eq!(code, 200, "{body}");
            let answer = waiting.join().unwrap().unwrap();
            assert_eq!(answer, Some(Answer::CouldNot("it is glued down".into())));
        });
        // Answered: the page lists it and has no open instruction.
        let s = page.shared.0.lock().unwrap();
        assert!(s.state.instruction.is_none());
        assert_eq!(
            s.state.history,
            ["7. move the unsure object #1 somewhere clear — could not (it is glued down)"]
        );
    }
}
