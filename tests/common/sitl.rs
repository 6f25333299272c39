//! A real ArduCopter SITL (the ArduPilot flight code built to run on this
//! machine) for the integration tests that need the real vehicle side of
//! the MAVLink protocols.
//!
//! ```ignore
//! mod sitl_common;
//! let Some(sitl) = sitl_common::Sitl::start(sitl_common::Home {
//!     lat: -35.363262, lon: 149.165237, alt_amsl: 584.0, heading_deg: 0.0,
//! }) else { return }; // skipped: no SITL binary, and CI did not ask for it
//! // `dhole upload plan.json --connect <sitl.connect()>` ...
//! ```
//!
//! Contract:
//! - The binary is `$DHOLE_SITL` (see [`binary`]).
//!   Its parameter defaults are `$DHOLE_SITL_DEFAULTS`, else `copter.parm`
//!   beside the binary when there is one (ArduPilot's own
//!   `Tools/autotest/default_params/copter.parm`).
//! - When the binary is missing the test is reported skipped, unless
//!   `DHOLE_REQUIRE_SITL` is set (as `.ci/run` sets it): then it fails.
//! - Each vehicle runs in its own temporary folder (it writes eeprom.bin,
//!   logs/ and terrain/ into its working directory), with wiped parameters
//!   and mission (`-w`), on an instance number no other test process on
//!   this machine holds: a lock file per instance under the system's
//!   temporary folder, held for the vehicle's life, and its TCP ports
//!   found free. Tests in one binary and in several binaries can run at
//!   once.
//! - `start` returns once the vehicle has a 3D GPS fix and its home (EKF
//!   origin) is set, so a mission upload is judged by the vehicle's rules,
//!   not by its boot.
//! - The helper holds SERIAL0 (TCP 5760 + 10 x instance) open for the
//!   vehicle's life: the simulation runs only while a client is connected
//!   there. The program under test talks to SERIAL1 ([`Sitl::connect`]);
//!   SERIAL2 ([`Sitl::serial2`]) is free for a test's own observer.
//! - Drop kills the process (by its id: SITL does not exit when its
//!   clients leave) and removes its folder.
#![allow(dead_code)]

use dhole::link::MavMessage;
#[allow(deprecated)]
use mavlink::dialects::ardupilotmega::{MavDataStream, REQUEST_DATA_STREAM_DATA};
use mavlink::{MavConnection, MavHeader};
use std::fs::File;
use std::io::Write;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// Where the vehicle boots: its home, and the direction it faces.
#[derive(Clone, Copy, Debug)]
pub struct Home {
    /// Degrees, WGS84.
    pub lat: f64,
    /// Degrees, WGS84.
    pub lon: f64,
    /// Metres above mean sea level: the simulated ground is flat at this height.
    pub alt_amsl: f64,
    /// Degrees clockwise from north.
    pub heading_deg: f64,
}

/// How the vehicle runs.
#[derive(Clone, Debug)]
pub struct Options {
    /// Simulated seconds per wall-clock second (10 runs comfortably on 2 cores).
    pub speedup: u32,
    /// Parameters set at boot on top of the defaults file, as (name, value).
    pub params: Vec<(String, f64)>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            speedup: 10,
            params: Vec::new(),
        }
    }
}

/// A running ArduCopter SITL, killed on drop.
pub struct Sitl {
    child: Child,
    instance: u16,
    dir: tempfile::TempDir,
    // Held for the vehicle's life: the instance number is ours while it is.
    _lock: File,
    // SERIAL0, kept open so the simulation runs.
    _serial0: Option<Arc<mavlink::Connection<MavMessage>>>,
}

/// The test could not get its vehicle: under CI (`DHOLE_REQUIRE_SITL` set)
/// that is a failure; elsewhere the test says it was skipped and why.
pub fn sitl_missing(what: &str) {
    if std::env::var_os("DHOLE_REQUIRE_SITL").is_some() {
        panic!("{what} (DHOLE_REQUIRE_SITL is set, so this test must run)");
    }
    eprintln!("SKIPPED: {what}");
}

/// The SITL binary named by `$DHOLE_SITL` (an ArduCopter SITL build;
/// `.ci/run` sets it when it finds one).
pub fn binary() -> Option<PathBuf> {
    let p = PathBuf::from(std::env::var_os("DHOLE_SITL")?);
    p.is_file().then_some(p)
}

fn defaults_for(bin: &Path) -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("DHOLE_SITL_DEFAULTS") {
        return Some(PathBuf::from(p));
    }
    let p = bin.parent()?.join("copter.parm");
    p.is_file().then_some(p)
}

/// SERIAL0, SERIAL1 and SERIAL2 of instance `n`.
fn ports(n: u16) -> [u16; 3] {
    [5760 + 10 * n, 5762 + 10 * n, 5763 + 10 * n]
}

/// Claim an instance number: its lock file locked by us, its ports free.
/// Instance 0 is left to people running SITL by hand.
fn claim_instance() -> (u16, File) {
    let dir = std::env::temp_dir().join("dhole-sitl-instances");
    std::fs::create_dir_all(&dir).expect("create the SITL instance lock folder");
    for n in 1..=60u16 {
        let Ok(file) = File::options()
            .create(true)
            .truncate(false)
            .write(true)
            .open(dir.join(format!("{n}.lock")))
        else {
            continue;
        };
        // SAFETY: flock on a file descriptor we own; the lock goes with it.
        use std::os::fd::AsRawFd;
        if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
            continue;
        }
        if ports(n)
            .iter()
            .all(|&p| TcpListener::bind(("127.0.0.1", p)).is_ok())
        {
            return (n, file);
        }
    }
    panic!("no free SITL instance number in 1..=60 (ports 5770..6363 busy?)");
}

#[derive(Default)]
struct Ready {
    fix: bool,
    home: bool,
    closed: bool,
}

impl Sitl {
    /// Start a vehicle at `home` with the default [`Options`]; `None` when
    /// the binary is missing and CI does not require it (reported skipped).
    pub fn start(home: Home) -> Option<Sitl> {
        Sitl::start_with(home, &Options::default())
    }

    /// Start a vehicle at `home`; see the module's contract.
    pub fn start_with(home: Home, options: &Options) -> Option<Sitl> {
        let Some(bin) = binary() else {
            sitl_missing("no ArduCopter SITL: set DHOLE_SITL to your arducopter SITL binary");
            return None;
        };
        let dir = tempfile::tempdir().expect("SITL folder");
        let mut defaults: Vec<String> = defaults_for(&bin)
            .map(|p| p.display().to_string())
            .into_iter()
            .collect();
        if !options.params.is_empty() {
            let extra = dir.path().join("extra.parm");
            let mut f = File::create(&extra).expect("write extra.parm");
            for (name, value) in &options.params {
                writeln!(f, "{name} {value}").expect("write extra.parm");
            }
            defaults.push(extra.display().to_string());
        }
        let (instance, lock) = claim_instance();
        let log = File::create(dir.path().join("sitl.log")).expect("SITL log");
        let mut cmd = Command::new(&bin);
        cmd.args(["--model", "+", "-w"])
            .args(["--speedup", &options.speedup.to_string()])
            .args(["-I", &instance.to_string()])
            .arg("--home")
            .arg(format!(
                "{},{},{},{}",
                home.lat, home.lon, home.alt_amsl, home.heading_deg
            ));
        if !defaults.is_empty() {
            cmd.arg("--defaults").arg(defaults.join(","));
        }
        let child = cmd
            .current_dir(dir.path())
            .stdin(Stdio::null())
            .stdout(log.try_clone().expect("SITL log"))
            .stderr(log)
            .spawn()
            .unwrap_or_else(|e| panic!("start {}: {e}", bin.display()));
        // From here on the vehicle is killed on drop, also when a wait panics.
        let mut sitl = Sitl {
            child,
            instance,
            dir,
            _lock: lock,
            _serial0: None,
        };
        sitl._serial0 = Some(sitl.open_serial0());
        Some(sitl)
    }

    fn open_serial0(&mut self) -> Arc<mavlink::Connection<MavMessage>> {
        let addr = format!("tcpout:127.0.0.1:{}", ports(self.instance)[0]);
        let deadline = Instant::now() + Duration::from_secs(60);
        let conn = loop {
            if let Ok(Some(status)) = self.child.try_wait() {
                panic!("SITL exited ({status}) before listening:\n{}", self.log());
            }
            if let Ok(c) = mavlink::connect::<MavMessage>(&addr) {
                break Arc::new(c);
            }
            if Instant::now() > deadline {
                panic!("SITL did not listen on {addr} within 60 s:\n{}", self.log());
            }
            std::thread::sleep(Duration::from_millis(100));
        };
        let ready = Arc::new((Mutex::new(Ready::default()), Condvar::new()));
        {
            let conn = conn.clone();
            let ready = ready.clone();
            std::thread::spawn(move || read_serial0(&conn, &ready));
        }
        // Every stream at 4 Hz on this channel only: GPS_RAW_INT and
        // HOME_POSITION say when the vehicle is ready. (Deprecated in
        // MAVLink, but ArduPilot serves its streams by it.)
        #[allow(deprecated)]
        let request = MavMessage::REQUEST_DATA_STREAM(REQUEST_DATA_STREAM_DATA {
            req_message_rate: 4,
            target_system: 1,
            target_component: 1,
            req_stream_id: MavDataStream::MAV_DATA_STREAM_ALL,
            start_stop: 1,
        });
        let header = MavHeader {
            system_id: 254,
            component_id: 190,
            sequence: 0,
        };
        let deadline = Instant::now() + Duration::from_secs(120);
        let (lock, cvar) = &*ready;
        let mut state = lock.lock().expect("SITL state");
        while !(state.fix && state.home) {
            if state.closed {
                panic!("SITL closed SERIAL0 while booting:\n{}", self.log());
            }
            if Instant::now() > deadline {
                panic!(
                    "SITL not ready (GPS fix {}, home {}) within 120 s:\n{}",
                    state.fix,
                    state.home,
                    self.log()
                );
            }
            drop(state);
            let _ = conn.send(&header, &request);
            state = lock.lock().expect("SITL state");
            state = cvar
                .wait_timeout(state, Duration::from_millis(500))
                .expect("SITL state")
                .0;
        }
        conn
    }

    /// The address `dhole --connect` takes: SERIAL1, `tcpout:127.0.0.1:5762+10N`.
    pub fn connect(&self) -> String {
        format!("tcpout:127.0.0.1:{}", ports(self.instance)[1])
    }

    /// A second free link for a test's own observer: SERIAL2, `tcpout:127.0.0.1:5763+10N`.
    pub fn serial2(&self) -> String {
        format!("tcpout:127.0.0.1:{}", ports(self.instance)[2])
    }

    /// The instance number (`-I N`): ports are 5760 + 10 x N and up.
    pub fn instance(&self) -> u16 {
        self.instance
    }

    /// The vehicle's working folder (eeprom.bin, logs/, terrain/, sitl.log).
    pub fn dir(&self) -> &Path {
        self.dir.path()
    }

    /// What the vehicle printed, for failure messages.
    pub fn log(&self) -> String {
        std::fs::read_to_string(self.dir.path().join("sitl.log")).unwrap_or_default()
    }
}

fn read_serial0(conn: &mavlink::Connection<MavMessage>, ready: &(Mutex<Ready>, Condvar)) {
    loop {
        let msg = match conn.recv() {
            Ok((_, msg)) => msg,
            // A read timeout is not the end of the link; anything else is.
            Err(mavlink::error::MessageReadError::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted
                ) =>
            {
                continue
            }
            Err(mavlink::error::MessageReadError::Io(_)) => break,
            Err(_) => continue,
        };
        let (lock, cvar) = ready;
        let mut state = match lock.lock() {
            Ok(s) => s,
            Err(_) => break,
        };
        match msg {
            MavMessage::GPS_RAW_INT(g) if g.fix_type as u8 >= 3 => state.fix = true,
            MavMessage::HOME_POSITION(_) => state.home = true,
            _ => continue,
        }
        cvar.notify_all();
    }
    if let Ok(mut state) = ready.0.lock() {
        state.closed = true;
    }
    ready.1.notify_all();
}

impl Drop for Sitl {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
