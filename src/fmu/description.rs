//! The `modelDescription.xml` of a vehicle's FMU (FMI 3.0, co-simulation only), and the
//! instantiation token that ties an instance to the resources it was exported with.

use std::fmt::Write;

use sha2::{Digest, Sha256};

use super::variables::{Causality, Interface, ValueType, Variable};

/// The FMU's model identifier: its binary is `binaries/x86_64-linux/hilbridge_vehicle.so`.
pub const MODEL_IDENTIFIER: &str = "hilbridge_vehicle";

/// The file the vehicle profile is in, under the FMU's `resources/`.
pub const VEHICLE_RESOURCE: &str = "vehicle.toml";

/// The file the scenario the FMU starts from is in, under `resources/`, if it was exported
/// from one.
pub const SCENARIO_RESOURCE: &str = "scenario.toml";

/// The FMU's resources as its token digests them: the vehicle profile, then the scenario.
pub fn resources<'a>(vehicle: &'a [u8], scenario: Option<&'a [u8]>) -> Vec<(&'static str, &'a [u8])> {
    let scenario = scenario.map(|bytes| (SCENARIO_RESOURCE, bytes));
    std::iter::once((VEHICLE_RESOURCE, vehicle)).chain(scenario).collect()
}

/// The value reference of the independent variable, `time` (s).
pub const TIME_REFERENCE: u32 = 0;

/// What the description says besides the variables.
#[derive(Clone, Debug, PartialEq)]
pub struct Header<'a> {
    /// The model's name (the vehicle profile's).
    pub model_name: &'a str,
    /// What it is.
    pub description: &'a str,
    /// The default communication step, s.
    pub step_s: f64,
    /// The default stop time, s.
    pub stop_s: Option<f64>,
}

/// The instantiation token of an FMU with these variables exported with these resources (file
/// name and bytes): a digest in the standard's GUID form.
pub fn instantiation_token(interface: &Interface, resources: &[(&str, &[u8])]) -> String {
    let mut hash = Sha256::new();
    hash.update(interface.kind.as_bytes());
    for variable in &interface.variables {
        hash.update(variable.name.as_bytes());
        hash.update([0]);
    }
    for (name, bytes) in resources {
        hash.update(name.as_bytes());
        hash.update((bytes.len() as u64).to_le_bytes());
        hash.update(bytes);
    }
    let hex: String = hash.finalize().iter().take(16).map(|b| format!("{b:02x}")).collect();
    format!("{{{}-{}-{}-{}-{}}}", &hex[..8], &hex[8..12], &hex[12..16], &hex[16..20], &hex[20..32])
}

/// The whole `modelDescription.xml`.
pub fn model_description(interface: &Interface, header: &Header, token: &str) -> String {
    let mut xml = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        xml,
        "<fmiModelDescription fmiVersion=\"3.0\" modelName=\"{}\" description=\"{}\" \
         generationTool=\"hilbridge {}\" instantiationToken=\"{token}\" variableNamingConvention=\"flat\">",
        escape(header.model_name),
        escape(header.description),
        env!("CARGO_PKG_VERSION"),
    );
    let _ = writeln!(
        xml,
        "  <CoSimulation modelIdentifier=\"{MODEL_IDENTIFIER}\" canHandleVariableCommunicationStepSize=\"true\" \
         canGetAndSetFMUState=\"false\" canSerializeFMUState=\"false\" hasEventMode=\"false\" \
         providesIntermediateUpdate=\"false\" canReturnEarlyAfterIntermediateUpdate=\"false\"/>"
    );
    unit_definitions(&mut xml, interface);
    xml.push_str("  <LogCategories>\n    <Category name=\"logStatusError\" description=\"why a call failed\"/>\n  </LogCategories>\n");
    let stop = header.stop_s.map(|s| format!(" stopTime=\"{}\"", number(s))).unwrap_or_default();
    let _ =
        writeln!(xml, "  <DefaultExperiment startTime=\"0\"{stop} stepSize=\"{}\"/>", number(header.step_s));
    xml.push_str("  <ModelVariables>\n");
    let _ = writeln!(
        xml,
        "    <Float64 name=\"time\" valueReference=\"{TIME_REFERENCE}\" causality=\"independent\" variability=\"continuous\" unit=\"s\" description=\"simulated time\"/>"
    );
    for variable in &interface.variables {
        model_variable(&mut xml, variable);
    }
    xml.push_str("  </ModelVariables>\n  <ModelStructure>\n");
    let outputs = interface.variables.iter().filter(|v| v.causality == Causality::Output);
    for variable in outputs.clone() {
        let _ = writeln!(xml, "    <Output valueReference=\"{}\"/>", variable.value_reference);
    }
    for variable in outputs {
        let _ = writeln!(xml, "    <InitialUnknown valueReference=\"{}\"/>", variable.value_reference);
    }
    xml.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    xml
}

fn unit_definitions(xml: &mut String, interface: &Interface) {
    let mut units: Vec<&str> = interface.variables.iter().map(|v| v.unit).filter(|u| !u.is_empty()).collect();
    units.push("s");
    units.sort_unstable();
    units.dedup();
    xml.push_str("  <UnitDefinitions>\n");
    for unit in units {
        let _ = writeln!(xml, "    <Unit name=\"{}\"/>", escape(unit));
    }
    xml.push_str("  </UnitDefinitions>\n");
}

fn model_variable(xml: &mut String, variable: &Variable) {
    let (element, variability) = match (variable.value_type, variable.causality) {
        (ValueType::Boolean, _) => ("Boolean", "discrete"),
        (ValueType::Float64, Causality::Parameter) => ("Float64", "fixed"),
        (ValueType::Float64, _) => ("Float64", "continuous"),
    };
    let causality = match variable.causality {
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Parameter => "parameter",
    };
    let _ = write!(
        xml,
        "    <{element} name=\"{}\" valueReference=\"{}\" causality=\"{causality}\" variability=\"{variability}\"",
        escape(&variable.name),
        variable.value_reference,
    );
    if !variable.unit.is_empty() {
        let _ = write!(xml, " unit=\"{}\"", escape(variable.unit));
    }
    if variable.causality != Causality::Output {
        let start = match variable.value_type {
            ValueType::Boolean => (variable.start != 0.0).to_string(),
            ValueType::Float64 => number(variable.start),
        };
        let _ = write!(xml, " start=\"{start}\"");
    }
    let _ = writeln!(xml, " description=\"{}\"/>", escape(&variable.description));
}

/// A number in the shortest text that reads back to it.
fn number(value: f64) -> String {
    let mut buffer = ryu::Buffer::new();
    buffer.format(value).to_owned()
}

fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            _ => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Integrator;

    fn interface() -> Interface {
        let text = include_str!("../../hw-profiles/vehicles/npsauv.toml");
        let model = crate::vehicle::registry::build("npsauv.toml", text, Integrator::default()).unwrap();
        Interface::of(model.as_ref())
    }

    #[test]
    fn the_description_declares_every_variable_once_with_its_reference_and_unit() {
        let interface = interface();
        let header = Header {
            model_name: "NPS AUV II",
            description: "a <test> & more",
            step_s: 0.02,
            stop_s: Some(300.0),
        };
        let xml = model_description(&interface, &header, "{token}");
        assert!(xml.contains("description=\"a &lt;test&gt; &amp; more\""));
        assert!(xml.contains("<DefaultExperiment startTime=\"0\" stopTime=\"300.0\" stepSize=\"0.02\"/>"));
        let rudder = interface.named("helm.rudder").unwrap();
        let line = format!(
            "<Float64 name=\"helm.rudder\" valueReference=\"{}\" causality=\"input\" variability=\"continuous\" unit=\"deg\" start=\"0.0\"",
            rudder.value_reference
        );
        assert!(xml.contains(&line), "{xml}");
        assert_eq!(
            xml.matches("<Output ").count(),
            interface.variables.iter().filter(|v| v.causality == Causality::Output).count()
        );
        assert!(xml.contains("<Unit name=\"m/s2\"/>"));
    }

    #[test]
    fn the_token_changes_with_the_resources() {
        let interface = interface();
        let a = instantiation_token(&interface, &[("vehicle.toml", b"kind = 1")]);
        let b = instantiation_token(&interface, &[("vehicle.toml", b"kind = 2")]);
        assert_ne!(a, b);
        assert_eq!(a.len(), 38);
        assert_eq!(a, instantiation_token(&interface, &[("vehicle.toml", b"kind = 1")]));
    }
}
