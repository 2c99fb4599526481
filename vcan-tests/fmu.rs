//! A team's FMU behind the cab (`kind = "fmu"`): every mapping checked against the FMU's model
//! description with the key's line, on FMUs made here from hilbridge's own description of the
//! UTNRS (the binary a stand-in: the checks come before it is loaded).

use std::io::Write;
use std::path::{Path, PathBuf};

use hilbridge::dynamics::Integrator;
use hilbridge::fmu::description::{Header, instantiation_token};
use hilbridge::fmu::{Interface, model_description};

/// A folder of this test's own, with an FMU of the UTNRS's variables in it (`fmi` its version,
/// `binary` whether it has a Linux x86-64 binary).
fn folder_with_fmu(name: &str, fmi: &str, binary: bool) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hilbridge-fmu-import-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(crate::repo_path("hw-profiles/vehicles/utnrs.toml")).unwrap();
    let model = hilbridge::vehicle::registry::build("utnrs.toml", &text, Integrator::Rk4).unwrap();
    let interface = Interface::of(model.as_ref());
    let token = instantiation_token(&interface, &[]);
    let header = Header { model_name: "utnrs", description: "test", step_s: 0.01, stop_s: None };
    let xml = model_description(&interface, &header, &token)
        .replace("fmiVersion=\"3.0\"", &format!("fmiVersion=\"{fmi}\""));
    let mut zip = zip::ZipWriter::new(std::fs::File::create(dir.join("vehicle.fmu")).unwrap());
    let options = zip::write::SimpleFileOptions::default();
    zip.start_file("modelDescription.xml", options).unwrap();
    zip.write_all(xml.as_bytes()).unwrap();
    if binary {
        zip.start_file("binaries/x86_64-linux/hilbridge_vehicle.so", options).unwrap();
        zip.write_all(b"not a shared library").unwrap();
    }
    zip.finish().unwrap();
    dir
}

fn load(dir: &Path, fmu_table: &str) -> String {
    let profile = dir.join("vehicle.toml");
    let text =
        format!("kind = \"fmu\"\n\n[vehicle]\nname = \"test\"\n\n[fmu]\nfile = \"vehicle.fmu\"\n{fmu_table}");
    std::fs::write(&profile, text).unwrap();
    hilbridge::vehicle::registry::load(&profile, Integrator::Rk4).unwrap_err().to_string()
}

#[test]
fn every_mapping_is_checked_against_the_fmus_variables_with_its_line() {
    let dir = folder_with_fmu("mappings", "3.0", true);
    let said = load(
        &dir,
        "[[fmu.input]]\nvariable = \"helm.rudderr\"\nrole = \"helm.rudder\"\n\n\
         [[fmu.input]]\nvariable = \"ballast.main_flood\"\nrole = \"throttle.main\"\n\n\
         [[fmu.input]]\nvariable = \"instrument.depth\"\nrole = \"helm.stern_angle\"\n\n\
         [[fmu.output]]\nvariable = \"instrument.depth\"\nquantity = \"instrument.dept\"\n\n\
         [fmu.state]\nnorth_m = \"north_m\"\nup_m = \"down_m\"\n\n\
         [fmu.parameters]\n\"start.depth_m\" = 10.0\n",
    );
    for expected in [
        "vehicle.toml:9:12: fmu.input[0].variable = \"helm.rudderr\": the FMU has no variable 'helm.rudderr' (hint: closest: helm.rudder",
        "fmu.input[1]: 'ballast.main_flood' is Boolean but throttle.main takes a Float64 (hint: map a variable of the role's type)",
        "fmu.input[2].variable = \"instrument.depth\": 'instrument.depth' is not an input of the FMU but its output",
        "fmu.output[0].quantity = \"instrument.dept\": 'instrument.dept' is no quantity or indicator (hint: closest: instrument.depth",
        "fmu.state.up_m = \"down_m\": no such column 'up_m' (hint: one of north_m, east_m, down_m",
        "fmu.parameters.start.depth_m = 10.0: the FMU has no variable 'start.depth_m' (hint: closest: start.north_m, start.east_m, start.down_m",
    ] {
        assert!(said.contains(expected), "missing {expected:?} in:\n{said}");
    }
    let valid = load(&dir, "map_by_name = true\n");
    assert!(valid.contains("cannot load") && valid.contains("hilbridge_vehicle.so"), "{valid}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_fmu_without_a_linux_binary_or_of_fmi_2_is_refused_at_its_file_key() {
    let dir = folder_with_fmu("no-binary", "3.0", false);
    let said = load(&dir, "map_by_name = true\n");
    assert!(
        said.contains("fmu.file = \"vehicle.fmu\": the FMU has no Linux x86-64 binary (binaries/x86_64-linux/hilbridge_vehicle.so); it has: none"),
        "{said}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
    let dir = folder_with_fmu("fmi2", "2.0", true);
    let said = load(&dir, "");
    assert!(said.contains("an FMI 2.0 FMU: the bridge loads FMI 3.0 co-simulation FMUs"), "{said}");
    std::fs::write(dir.join("vehicle.fmu"), b"not a zip").unwrap();
    let said = load(&dir, "");
    assert!(said.contains("is not an FMU (a zip archive)"), "{said}");
    std::fs::remove_dir_all(&dir).unwrap();
}
