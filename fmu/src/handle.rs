//! What an `fmi3Instance` points to: the instance, its name, and the importer's logger; how it
//! is made from the FMU's resources; and how every call reports its refusal.

use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use hilbridge::dynamics::{Integrator, VehicleModel};
use hilbridge::fmu::description::{SCENARIO_RESOURCE, VEHICLE_RESOURCE};
use hilbridge::fmu::description::{instantiation_token, resources};
use hilbridge::fmu::{FmuError, Instance};
use hilbridge::scenario::AnyScenario;

/// `fmi3Status`.
pub type Status = c_int;
/// `fmi3OK`.
pub const OK: Status = 0;
/// `fmi3Error`.
pub const ERROR: Status = 3;
/// `fmi3Fatal`.
pub const FATAL: Status = 4;

/// `fmi3LogMessageCallback`.
pub type LogMessage = unsafe extern "C" fn(
    environment: *mut c_void,
    status: Status,
    category: *const c_char,
    message: *const c_char,
);

/// One instance, behind the importer's `fmi3Instance`.
#[derive(Debug)]
pub struct Handle {
    instance: Instance,
    name: String,
    logger: Logger,
}

/// The importer's logger and its environment.
#[derive(Clone, Copy, Debug)]
pub struct Logger {
    environment: *mut c_void,
    log: Option<LogMessage>,
}

impl Logger {
    /// The logger an importer gave.
    pub fn new(environment: *mut c_void, log: Option<LogMessage>) -> Logger {
        Logger { environment, log }
    }

    /// Sends a message in the `logStatusError` category.
    pub fn error(&self, status: Status, name: &str, message: &str) {
        let Some(log) = self.log else { return };
        let text =
            CString::new(format!("hilbridge FMU {name}: {message}").replace('\0', " ")).unwrap_or_default();
        // SAFETY: the importer gave this callback for exactly these arguments; both strings
        // live until it returns.
        unsafe { log(self.environment, status, c"logStatusError".as_ptr(), text.as_ptr()) };
    }
}

/// The arguments of `fmi3InstantiateCoSimulation` this FMU uses.
#[derive(Debug)]
pub struct Instantiate<'a> {
    /// The instance's name.
    pub name: &'a str,
    /// The token from the importer's copy of modelDescription.xml.
    pub token: &'a str,
    /// The FMU's unpacked `resources` folder.
    pub resources: &'a Path,
}

impl Handle {
    /// A new instance from the FMU's resources, if they are there and match the token.
    pub fn instantiate(args: &Instantiate, logger: Logger) -> Option<Box<Handle>> {
        match build(args) {
            Ok(instance) => Some(Box::new(Handle { instance, name: args.name.to_owned(), logger })),
            Err(why) => {
                logger.error(ERROR, args.name, &why);
                None
            }
        }
    }

    /// Runs `call` on the instance: its refusal is logged and returned as `fmi3Error`, a panic
    /// as `fmi3Fatal`.
    pub fn call(&mut self, call: impl FnOnce(&mut Instance) -> Result<(), FmuError>) -> Status {
        match catch_unwind(AssertUnwindSafe(|| call(&mut self.instance))) {
            Ok(Ok(())) => OK,
            Ok(Err(error)) => {
                self.logger.error(ERROR, &self.name, &error.to_string());
                ERROR
            }
            Err(_) => {
                self.logger.error(FATAL, &self.name, "panicked (a bug in hilbridge: please report it)");
                FATAL
            }
        }
    }

    /// The instance is in step mode.
    pub fn phase_is_step(&self) -> bool {
        self.instance.phase() == hilbridge::fmu::Phase::Step
    }

    /// Logs that a function this FMU does not provide was called.
    pub fn unsupported(&self, function: &str) -> Status {
        let message = format!(
            "{function} is not supported (hint: this FMU is co-simulation only, with Float64 and Boolean variables)"
        );
        self.logger.error(ERROR, &self.name, &message);
        ERROR
    }
}

/// The `&str` of a C string, if it is one.
///
/// # Safety
/// `text` is null or a NUL-terminated string that outlives `'a`.
pub unsafe fn text<'a>(text: *const c_char) -> Option<&'a str> {
    // SAFETY: the caller's promise.
    (!text.is_null()).then(|| unsafe { CStr::from_ptr(text) }.to_str().ok()).flatten()
}

/// The resources folder a `resourcePath` names (FMI 3.0: an absolute path, usually ending in a
/// separator; a `file:` URI is taken too).
pub fn resources_folder(path: &str) -> PathBuf {
    PathBuf::from(path.strip_prefix("file://").unwrap_or(path))
}

fn build(args: &Instantiate) -> Result<Instance, String> {
    let read = |file: &str| std::fs::read(args.resources.join(file));
    let vehicle = read(VEHICLE_RESOURCE).map_err(|e| {
        format!(
            "cannot read {}: {e} (hint: the FMU's resources are incomplete)",
            args.resources.join(VEHICLE_RESOURCE).display()
        )
    })?;
    let scenario = read(SCENARIO_RESOURCE).ok();
    let make = maker(args.resources, &vehicle, scenario.as_deref())?;
    let instance = Instance::new(make).map_err(|e| e.to_string())?;
    let expected = instantiation_token(instance.interface(), &resources(&vehicle, scenario.as_deref()));
    if expected != args.token {
        return Err(format!(
            "instantiation token {} does not match this FMU's resources ({expected}) (hint: unpack the FMU afresh)",
            args.token
        ));
    }
    Ok(instance)
}

/// What builds the vehicle afresh: its profile's model, or the scenario's vehicle at the
/// scenario's start.
fn maker(
    resources: &Path,
    vehicle: &[u8],
    scenario: Option<&[u8]>,
) -> Result<hilbridge::fmu::instance::Build, String> {
    let utf8 = |bytes: &[u8], file: &str| {
        String::from_utf8(bytes.to_vec()).map_err(|_| format!("{file} is not UTF-8 text"))
    };
    match scenario {
        Some(scenario) => {
            let path = resources.join(SCENARIO_RESOURCE);
            let scenario: AnyScenario =
                hilbridge::scenario::parse_any(&path, &utf8(scenario, SCENARIO_RESOURCE)?)
                    .map_err(|e| e.to_string())?;
            Ok(Box::new(move || scenario.vehicle_at_start()))
        }
        None => {
            let text = utf8(vehicle, VEHICLE_RESOURCE)?;
            let file = resources.join(VEHICLE_RESOURCE).display().to_string();
            Ok(Box::new(move || -> Result<Box<dyn VehicleModel>, String> {
                hilbridge::vehicle::registry::build(&file, &text, Integrator::default())
                    .map_err(|e| e.to_string())
            }))
        }
    }
}
