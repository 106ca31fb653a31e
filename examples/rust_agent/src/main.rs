//! An outside robot agent for swarm in Rust, written against docs/protocol.md only.
//!
//! The same greedy planner as examples/external_agent.py: head straight for the target by one moving step;
//! if that point comes within `--margin` of anything sensed, try directions turned by ±15°, ±30°, … and take
//! the first safe one; if none is safe, stay put.
//!
//! `--drive auto|waypoint|velocity` (default `auto`), as in examples/external_agent.py: `waypoint` sends the
//! waypoint (`cmd.waypoint`); `velocity` sends `cmd.velocity` {"v": m/s, "omega": rad/s} computed here from the
//! sensed `position` and `heading`: ω = clamp(bearing error / dt, ±max_angular_speed),
//! v = clamp(distance / dt, 0, max_speed) · max(0, cos(bearing error)), within the limits of
//! `join_ok.robot.kinematics` (acceleration limits counted from the previous command); if that tick's arc would
//! end within `--margin` of a sensed body (and closer than now), it turns in place instead. `auto` is `velocity`
//! when `join_ok.robot.kinematics.kind` is "unicycle", else `waypoint` (holonomic robots, worlds without
//! kinematics, and Ackermann cars, which cannot turn in place: the world's own controller follows their
//! waypoints). `--drive velocity` on a car falls back to waypoints, saying so.
//!
//!     cargo run --release -- --connect tcp/127.0.0.1:7447 --run-id demo --robot r0 --credentials robot-r0.json
//!
//! `--credentials` names the robot's own credentials file (docs/protocol.md, Security): the Zenoh user and
//! password this agent logs in with. Leave it out only for a world started with `--insecure`.

use std::time::{Duration, Instant};

use serde_json::{json, Value};
use zenoh::sample::SampleKind;

type Error = Box<dyn std::error::Error + Send + Sync>;

const PROTOCOL_VERSION: i64 = 1;

struct Args {
    connect: String,
    run_id: String,
    robot: String,
    margin: f64,
    join_timeout: f64,
    credentials: Option<String>,
    drive: String,
}

fn parse_args() -> Result<Args, Error> {
    let mut args = Args {
        connect: "tcp/127.0.0.1:7447".into(),
        run_id: "default".into(),
        robot: String::new(),
        margin: 0.3,
        join_timeout: 30.0,
        credentials: None,
        drive: "auto".into(),
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let value = it.next().ok_or(format!("{flag} needs a value"))?;
        match flag.as_str() {
            "--connect" => args.connect = value,
            "--run-id" => args.run_id = value,
            "--robot" => args.robot = value,
            "--margin" => args.margin = value.parse()?,
            "--join-timeout" => args.join_timeout = value.parse()?,
            "--credentials" => args.credentials = Some(value),
            "--drive" if ["auto", "waypoint", "velocity"].contains(&value.as_str()) => args.drive = value,
            "--drive" => return Err(format!("--drive must be auto, waypoint or velocity, not {value}").into()),
            other => return Err(format!("unknown flag {other}").into()),
        }
    }
    if args.robot.is_empty() {
        return Err("--robot is required".into());
    }
    Ok(args)
}

fn log(robot: &str, text: &str) {
    eprintln!("[rust {robot}] {text}");
}

fn point(value: &Value) -> Option<(f64, f64)> {
    Some((value.get(0)?.as_f64()?, value.get(1)?.as_f64()?))
}

/// The sensed bodies (obstacles and peers): centre and radius.
fn bodies(sense: &Value) -> Option<Vec<((f64, f64), f64)>> {
    let mut bodies = Vec::new();
    for key in ["obstacles", "peers"] {
        for body in sense[key].as_array()? {
            bodies.push((point(&body["position"])?, body["radius"].as_f64()?));
        }
    }
    Some(bodies)
}

/// `angle` in [-π, π].
fn wrap(angle: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    angle - tau * (angle / tau).round()
}

/// Where a robot at `p` facing `heading` is after driving (v, ω) for t seconds: on an arc whose chord has the
/// length v·t·sin(ω·t/2)/(ω·t/2), in the direction heading + ω·t/2.
fn arc_end(p: (f64, f64), heading: f64, v: f64, omega: f64, t: f64) -> (f64, f64) {
    let half = 0.5 * omega * t;
    let chord = v * t * if half.abs() > 1e-9 { half.sin() / half } else { 1.0 };
    (p.0 + chord * (heading + half).cos(), p.1 + chord * (heading + half).sin())
}

/// Velocity commands within the limits in `join_ok.robot.kinematics` (a limit that is null or absent does not
/// apply).
struct Drive {
    dt: f64,
    max_speed: f64,
    max_turn: Option<f64>,
    max_acceleration: Option<f64>,
    max_turn_acceleration: Option<f64>,
    v: f64, // our previous command: the acceleration limits count from it
    omega: f64,
}

impl Drive {
    fn new(kinematics: &Value, dt: f64) -> Option<Drive> {
        Some(Drive {
            dt,
            max_speed: kinematics["max_speed"].as_f64()?,
            max_turn: kinematics["max_angular_speed"].as_f64(),
            max_acceleration: kinematics["max_acceleration"].as_f64(),
            max_turn_acceleration: kinematics["max_angular_acceleration"].as_f64(),
            v: 0.0,
            omega: 0.0,
        })
    }

    fn limit(&self, v: f64, omega: f64) -> (f64, f64) {
        let mut v = v.clamp(-self.max_speed, self.max_speed);
        let mut omega = omega;
        if let Some(a) = self.max_acceleration {
            v = v.clamp(self.v - a * self.dt, self.v + a * self.dt);
        }
        if let Some(top) = self.max_turn {
            omega = omega.clamp(-top, top);
        }
        if let Some(a) = self.max_turn_acceleration {
            omega = omega.clamp(self.omega - a * self.dt, self.omega + a * self.dt);
        }
        (v, omega)
    }

    /// (v, ω) toward `waypoint` this tick, turning in place if that arc is not safe.
    fn toward(&mut self, sense: &Value, waypoint: (f64, f64), radius: f64, margin: f64) -> Option<(f64, f64)> {
        let here = point(&sense["position"])?;
        let heading = sense["heading"].as_f64()?;
        let (dx, dy) = (waypoint.0 - here.0, waypoint.1 - here.1);
        let distance = dx.hypot(dy);
        let error = if distance > 1e-9 { wrap(dy.atan2(dx) - heading) } else { 0.0 };
        let speed = (distance / self.dt).clamp(0.0, self.max_speed) * error.cos().max(0.0);
        let (mut v, mut omega) = self.limit(speed, error / self.dt);
        let bodies = bodies(sense)?;
        let landing = arc_end(here, heading, v, omega, self.dt);
        if v != 0.0 && clearance(landing, radius, &bodies) < margin.min(clearance(here, radius, &bodies)) {
            (v, omega) = self.limit(0.0, omega);
        }
        (self.v, self.omega) = (v, omega);
        Some((v, omega))
    }
}

/// ("velocity" or "waypoint", why): the rule of `--drive` (see the top of this file).
fn drive_mode(choice: &str, kinematics: &Value) -> (&'static str, String) {
    let kind = kinematics["kind"].as_str().unwrap_or("holonomic").to_string();
    let refused = |why: &str| ("waypoint", format!("{kind}; --drive velocity refused: {why}"));
    match choice {
        "auto" if kind == "unicycle" => ("velocity", kind),
        "auto" | "waypoint" => ("waypoint", kind),
        _ if kinematics.is_null() => refused("no kinematics in join_ok"),
        _ if kind == "ackermann" => refused("a car cannot turn in place"),
        _ => ("velocity", kind),
    }
}

/// Smallest surface-to-surface gap between a robot at `p` and every sensed body.
fn clearance(p: (f64, f64), radius: f64, bodies: &[((f64, f64), f64)]) -> f64 {
    bodies
        .iter()
        .map(|((x, y), r)| ((p.0 - x).hypot(p.1 - y)) - r - radius)
        .fold(f64::INFINITY, f64::min)
}

fn greedy_waypoint(sense: &Value, radius: f64, step: f64, margin: f64) -> Option<(f64, f64)> {
    let (x, y) = point(&sense["position"])?;
    let Some((tx, ty)) = point(&sense["target"]) else { return Some((x, y)) };
    let distance = (tx - x).hypot(ty - y);
    if distance < 1e-9 {
        return Some((x, y));
    }
    let reach = step.min(distance);
    let heading = (ty - y).atan2(tx - x);
    let bodies = bodies(sense)?;
    let mut turns = vec![0i32];
    for k in (15..=180).step_by(15) {
        turns.push(k);
        turns.push(-k);
    }
    for turn in turns {
        let angle = heading + (turn as f64).to_radians();
        let candidate = (x + reach * angle.cos(), y + reach * angle.sin());
        if clearance(candidate, radius, &bodies) >= margin {
            return Some(candidate);
        }
    }
    Some((x, y))
}

/// The Zenoh login (`{"user": …, "password": …}`) in a credentials file.
fn login(path: &str) -> Result<String, Error> {
    let file: Value = serde_json::from_str(&std::fs::read_to_string(path)?)?;
    let user = file["user"].as_str().ok_or(format!("{path}: no user"))?;
    let password = file["password"].as_str().ok_or(format!("{path}: no password"))?;
    Ok(json!({"user": user, "password": password}).to_string())
}

async fn open(connect: &str, credentials: Option<&str>, patience: f64) -> Result<zenoh::Session, Error> {
    let deadline = Instant::now() + Duration::from_secs_f64(patience);
    let login = credentials.map(login).transpose()?;
    loop {
        let mut config = zenoh::Config::default();
        config.insert_json5("mode", r#""client""#)?;
        config.insert_json5("connect/endpoints", &format!(r#"["{connect}"]"#))?;
        config.insert_json5("scouting/multicast/enabled", "false")?;
        config.insert_json5("transport/link/tx/lease", "1000")?;
        if let Some(login) = &login {
            config.insert_json5("transport/auth/usrpwd", login)?; // the world checks it before anything else
        }
        match zenoh::open(config).await {
            Ok(session) => return Ok(session),
            Err(error) if Instant::now() > deadline => return Err(error),
            Err(_) => tokio::time::sleep(Duration::from_millis(200)).await, // the world may not be up yet
        }
    }
}

async fn join(session: &zenoh::Session, prefix: &str, robot: &str, patience: f64) -> Result<Value, Error> {
    // the same in every attempt: a retry after a late reply gets the grant that reply carried
    let clock = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
    let nonce = format!("{:08x}{:08x}", std::process::id(), clock.subsec_nanos() ^ (clock.as_secs() as u32));
    let request = json!({"v": PROTOCOL_VERSION, "type": "join", "robot": robot, "pid": std::process::id(),
                         "agent": "examples/rust_agent", "nonce": nonce});
    let deadline = Instant::now() + Duration::from_secs_f64(patience);
    while Instant::now() < deadline {
        let replies = session
            .get(format!("{prefix}/join/{robot}"))
            .payload(request.to_string())
            .timeout(Duration::from_secs(1))
            .await?;
        while let Ok(reply) = replies.recv_async().await {
            if let Ok(sample) = reply.result() {
                let message: Value = serde_json::from_str(&sample.payload().try_to_string()?)?;
                if message["type"] == "join_ok" {
                    return Ok(message);
                }
                return Err(format!("join refused: {}", message["reason"]).into());
            }
        }
        tokio::time::sleep(Duration::from_millis(200)).await; // nobody answered yet
    }
    Err(format!("no world answered within {patience} s").into())
}

async fn run(args: &Args) -> Result<i32, Error> {
    let prefix = format!("swarm/{}", args.run_id);
    let session = open(&args.connect, args.credentials.as_deref(), args.join_timeout).await?;
    // Declared entities live as long as these bindings: dropping one undeclares it.
    let world_alive = session.liveliness().declare_subscriber(format!("{prefix}/world/alive")).history(true).await?;
    let status = session.declare_subscriber(format!("{prefix}/status")).await?;
    let welcome = join(&session, &prefix, &args.robot, args.join_timeout).await?;
    let token = welcome["token"].as_str().ok_or("join_ok without a token")?.to_string();
    let radius = welcome["robot"]["radius"].as_f64().ok_or("join_ok without a radius")?;
    let step = welcome["robot"]["moving_step"].as_f64().ok_or("join_ok without a moving step")?;
    let sense = session.declare_subscriber(format!("{prefix}/sense/{}", args.robot)).await?;
    let _presence = session.liveliness().declare_token(format!("{prefix}/alive/{}", args.robot)).await?;
    let commands = session.declare_publisher(format!("{prefix}/cmd/{}", args.robot)).await?;
    log(&args.robot, &format!("joined run {} at tick {}", args.run_id, welcome["tick"]));
    let kinematics = &welcome["robot"]["kinematics"];
    let (mode, why) = drive_mode(&args.drive, kinematics);
    let dt = welcome["dt"].as_f64().ok_or("join_ok without dt")?;
    let mut drive = if mode == "velocity" {
        Some(Drive::new(kinematics, dt).ok_or("join_ok's kinematics without max_speed")?)
    } else {
        None
    };
    log(&args.robot, &format!("driving {} ({why}) by {mode} commands", args.robot));
    let (mut velocities, mut waypoints) = (0u64, 0u64);
    let mut world_gone: Option<Instant> = None;
    let code = loop {
        tokio::select! {
            Ok(sample) = sense.recv_async() => {
                let message: Value = serde_json::from_str(&sample.payload().try_to_string()?)?;
                if let Some((x, y)) = greedy_waypoint(&message, radius, step, args.margin) {
                    let tick = &message["tick"];
                    let mut command = json!({"v": PROTOCOL_VERSION, "type": "cmd", "tick": tick, "token": token});
                    // a world that sends no heading gets waypoints
                    match drive.as_mut().and_then(|d| d.toward(&message, (x, y), radius, args.margin)) {
                        Some((v, omega)) => {
                            command["velocity"] = json!({"v": v, "omega": omega});
                            velocities += 1;
                        }
                        None => {
                            command["waypoint"] = json!([x, y]);
                            waypoints += 1;
                        }
                    }
                    commands.put(command.to_string()).await?;
                }
            }
            Ok(sample) = status.recv_async() => {
                let message: Value = serde_json::from_str(&sample.payload().try_to_string()?)?;
                if message["phase"] == "ended" {
                    log(&args.robot, &format!("run ended: {}", message["outcome"]));
                    log(&args.robot, &format!("sent {velocities} velocity and {waypoints} waypoint commands"));
                    break 0;
                }
            }
            Ok(sample) = world_alive.recv_async() => {
                world_gone = if sample.kind() == SampleKind::Delete { Some(Instant::now()) } else { None };
            }
            _ = tokio::time::sleep(Duration::from_millis(250)) => {}
        }
        if world_gone.is_some_and(|t| t.elapsed() > Duration::from_secs(1)) {
            log(&args.robot, "the world disappeared; exiting");
            break 3;
        }
    };
    session.close().await?;
    Ok(code)
}

#[tokio::main]
async fn main() {
    let args = match parse_args() {
        Ok(args) => args,
        Err(error) => {
            eprintln!("swarm-rust-agent: error: {error}");
            std::process::exit(2);
        }
    };
    let code = match run(&args).await {
        Ok(code) => code,
        Err(error) => {
            log(&args.robot, &format!("{error}"));
            4
        }
    };
    std::process::exit(code);
}
