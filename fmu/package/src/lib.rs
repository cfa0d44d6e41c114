//! # spinal-fmu-package
//!
//! Builds the two FMU cdylibs and packs `NeuralController.fmu`, `QuadrupedPlant.fmu` and `Quadruped.ssp`: the one
//! packer, behind `spinal fmu build` (cli) and the import tests and benchmark of `fmu/import`.
//!
//! The model description of each FMU is asked from the built binary itself (`spinalFmi2ModelDescription`, exported
//! by `spinal_fmi2::export_fmu!`), so the XML is generated from the very variable table the binary serves and its
//! GUID is the one the binary checks in `fmi2Instantiate`. The SSP connects the plant's outputs to the
//! controller's inputs and the controller's torques to the plant's inputs by identical variable names.

use std::ffi::{CStr, CString, c_char};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Where the two FMU binaries come from.
pub enum Binaries {
    /// `cargo build --workspace` (release, or the dev profile if `debug`), reading the `.so` paths from cargo.
    Cargo { debug: bool },
    /// `libNeuralController.so` and `libQuadrupedPlant.so` already built in this directory.
    Dir(PathBuf),
}

/// One packed FMU.
pub struct PackedFmu {
    /// modelIdentifier (`NeuralController`, `QuadrupedPlant`).
    pub identifier: &'static str,
    pub path: PathBuf,
    pub variables: usize,
    pub guid: String,
    pub bytes: usize,
}

/// What [`build`] wrote.
pub struct Packed {
    pub fmus: Vec<PackedFmu>,
    pub ssp: PathBuf,
    pub ssp_bytes: usize,
}

impl Packed {
    /// The `.fmu` of model `identifier`.
    pub fn fmu(&self, identifier: &str) -> &Path {
        &self
            .fmus
            .iter()
            .find(|f| f.identifier == identifier)
            .unwrap_or_else(|| panic!("no FMU {identifier}: the models are {MODELS:?}"))
            .path
    }
}

pub const CONTROLLER: &str = "NeuralController";
pub const PLANT: &str = "QuadrupedPlant";

/// The two models: (cargo package, modelIdentifier, SSP component name).
const MODELS: [(&str, &str, &str); 2] = [
    ("spinal-fmu-neural-controller", CONTROLLER, "controller"),
    ("spinal-fmu-quadruped-plant", PLANT, "plant"),
];

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .nth(2)
        .expect("fmu/package/ is two levels below the workspace root")
        .to_path_buf()
}

/// Runs cargo for the two cdylibs and returns the path of each `.so` (from cargo's artifact messages).
fn cargo_build(debug: bool) -> Result<Vec<PathBuf>, String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let root = workspace_root();
    let mut cmd = Command::new(&cargo);
    cmd.arg("build")
        .arg("--manifest-path")
        .arg(root.join("Cargo.toml"))
        .arg("--message-format=json-render-diagnostics");
    if !debug {
        cmd.arg("--release");
    }
    // The whole workspace, not just the two packages: the same package selection as a workspace build resolves
    // the same dependency features, so nothing already built is rebuilt; only the cdylibs are added.
    cmd.arg("--workspace");
    eprintln!(
        "spinal fmu build: {cargo} build {}--workspace (for {} and {})",
        if debug { "" } else { "--release " },
        MODELS[0].0,
        MODELS[1].0
    );
    let out = cmd
        .stderr(std::process::Stdio::inherit())
        .output()
        .map_err(|e| format!("cannot run {cargo}: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "cargo build of the FMU binaries failed ({})",
            out.status
        ));
    }
    let mut libs = vec![None, None];
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let Ok(msg) = serde_json::from_str::<serde_json::Value>(line) else {
            continue;
        };
        if msg["reason"] != "compiler-artifact" {
            continue;
        }
        let name = msg["target"]["name"].as_str().unwrap_or("");
        for (k, (_, id, _)) in MODELS.iter().enumerate() {
            if name == *id
                && let Some(files) = msg["filenames"].as_array()
            {
                libs[k] = files
                    .iter()
                    .filter_map(|f| f.as_str())
                    .find(|f| f.ends_with(".so"))
                    .map(PathBuf::from);
            }
        }
    }
    libs.into_iter()
        .zip(MODELS)
        .map(|(l, (_, id, _))| l.ok_or_else(|| format!("cargo did not report the {id} library")))
        .collect()
}

fn find_libs(dir: &Path) -> Result<Vec<PathBuf>, String> {
    MODELS
        .iter()
        .map(|(_, id, _)| {
            let p = dir.join(format!("lib{id}.so"));
            if p.is_file() {
                Ok(p)
            } else {
                Err(format!(
                    "{} not found: build it with `cargo build --release -p {}` or drop --no-build",
                    p.display(),
                    MODELS.iter().find(|m| m.1 == *id).map_or("", |m| m.0)
                ))
            }
        })
        .collect()
}

fn now_utc() -> String {
    // SOURCE_DATE_EPOCH makes the archives reproducible.
    let secs = std::env::var("SOURCE_DATE_EPOCH")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs())
        });
    spinal_fmi2::description::format_date(secs)
}

/// Loads a built FMU binary and asks it for its model description (checking that it is an FMI 2.0 binary).
fn description_of(lib: &Path, date: &str) -> Result<String, String> {
    unsafe {
        let l = libloading::Library::new(lib).map_err(|e| format!("{}: {e}", lib.display()))?;
        let version: libloading::Symbol<unsafe extern "C" fn() -> *const c_char> = l
            .get(b"fmi2GetVersion\0")
            .map_err(|e| format!("{}: {e}", lib.display()))?;
        let platform: libloading::Symbol<unsafe extern "C" fn() -> *const c_char> = l
            .get(b"fmi2GetTypesPlatform\0")
            .map_err(|e| format!("{}: {e}", lib.display()))?;
        let v = CStr::from_ptr(version()).to_string_lossy().into_owned();
        let p = CStr::from_ptr(platform()).to_string_lossy().into_owned();
        if v != "2.0" || p != "default" {
            return Err(format!(
                "{}: fmi2GetVersion {v}, fmi2GetTypesPlatform {p}",
                lib.display()
            ));
        }
        let describe: libloading::Symbol<unsafe extern "C" fn(*const c_char) -> *mut c_char> = l
            .get(b"spinalFmi2ModelDescription\0")
            .map_err(|e| format!("{}: {e}", lib.display()))?;
        let free: libloading::Symbol<unsafe extern "C" fn(*mut c_char)> = l
            .get(b"spinalFmi2FreeString\0")
            .map_err(|e| format!("{}: {e}", lib.display()))?;
        let d = CString::new(date).expect("no NUL");
        let p = describe(d.as_ptr());
        if p.is_null() {
            return Err(format!("{}: no model description", lib.display()));
        }
        let xml = CStr::from_ptr(p).to_string_lossy().into_owned();
        free(p);
        Ok(xml)
    }
}

/// A variable as the SSP needs it.
#[derive(Clone, Debug)]
struct Var {
    name: String,
    causality: String,
    ty: String,
    unit: Option<String>,
    description: String,
}

struct Desc {
    guid: String,
    description: String,
    vars: Vec<Var>,
    units: Vec<(String, Vec<(String, String)>)>,
}

fn parse(xml: &str) -> Result<Desc, String> {
    let doc = roxmltree::Document::parse(xml).map_err(|e| format!("model description: {e}"))?;
    let root = doc.root_element();
    let mut vars = Vec::new();
    for sv in root
        .descendants()
        .filter(|n| n.has_tag_name("ScalarVariable"))
    {
        let ty = sv
            .children()
            .find(|c| c.is_element())
            .ok_or("a ScalarVariable without a type")?;
        vars.push(Var {
            name: sv.attribute("name").unwrap_or("").into(),
            causality: sv.attribute("causality").unwrap_or("local").into(),
            ty: ty.tag_name().name().into(),
            unit: ty.attribute("unit").map(str::to_string),
            description: sv.attribute("description").unwrap_or("").into(),
        });
    }
    let units = root
        .descendants()
        .filter(|n| n.has_tag_name("Unit"))
        .map(|u| {
            let base = u
                .children()
                .find(|c| c.has_tag_name("BaseUnit"))
                .map(|b| {
                    b.attributes()
                        .map(|a| (a.name().to_string(), a.value().to_string()))
                        .collect()
                })
                .unwrap_or_default();
            (u.attribute("name").unwrap_or("").to_string(), base)
        })
        .collect();
    Ok(Desc {
        guid: root.attribute("guid").unwrap_or("").into(),
        description: root.attribute("description").unwrap_or("").into(),
        vars,
        units,
    })
}

use spinal_fmi2::description::esc;

fn documentation(id: &str, d: &Desc) -> String {
    let mut rows = String::new();
    for v in &d.vars {
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            esc(&v.name),
            esc(&v.causality),
            esc(&v.ty),
            esc(v.unit.as_deref().unwrap_or("")),
            esc(&v.description)
        ));
    }
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{id}</title>
<style>body{{font-family:sans-serif;max-width:70em;margin:2em auto}}td,th{{padding:2px 8px;text-align:left;vertical-align:top}}tr:nth-child(even){{background:#f4f4f4}}</style>
</head><body>
<h1>{id}</h1>
<p>{desc}</p>
<p>FMI 2.0 Co-Simulation, GUID <code>{guid}</code>, built by spinal (<code>spinal fmu build</code>).</p>
<h2>Schedule</h2>
<p>At communication point t<sub>k</sub>: the plant outputs Sensors<sub>k</sub>; the controller's <code>fmi2DoStep(t<sub>k</sub>, h)</code>
computes Commands<sub>k</sub> from the sensor inputs set before it and exposes them as outputs; the plant takes
them as inputs and its <code>fmi2DoStep(t<sub>k</sub>, h)</code> holds them over [t<sub>k</sub>, t<sub>k</sub>+h].
Longer communication steps are split internally (controller: into control periods; plant: into internal steps).</p>
<h2>Naming</h2>
<p>Structured names: leg prefix <code>lf</code>, <code>lh</code>, <code>rf</code>, <code>rh</code> (legs 1..4 of the papers), then the joint
(<code>hip_yaw</code>, <code>hip_pitch</code>, <code>knee</code>, <code>ankle</code>, <code>extension</code>, <code>hip_roll</code>) and the quantity
(<code>angle</code>, <code>rate</code>, <code>torque</code>). SI units; pitch angles positive when the toe moves forward, hip yaw and hip roll
when it moves left; body pitch nose-up positive,
roll right-side-down positive. Controller parameters are <code>params.&lt;TOML key&gt;</code> (arrays 1-based) and
<code>mechanisms.&lt;switch&gt;</code>; parameters that are not set follow the chosen preset.</p>
<h2>Variables</h2>
<table><tr><th>name</th><th>causality</th><th>type</th><th>unit</th><th>description</th></tr>
{rows}</table>
</body></html>
"#,
        desc = esc(&d.description),
        guid = esc(&d.guid)
    )
}

fn fmu_archive(id: &str, xml: &str, lib: &[u8], d: &Desc) -> Vec<u8> {
    let mut z = spinal_fmi2::pack::Zip::new();
    z.add("modelDescription.xml", xml.as_bytes().to_vec());
    z.add(&format!("binaries/linux64/{id}.so"), lib.to_vec());
    z.add(
        "documentation/index.html",
        documentation(id, d).into_bytes(),
    );
    z.to_bytes()
}

fn connector(v: &Var, kind: &str) -> String {
    let ty = match (v.ty.as_str(), &v.unit) {
        ("Real", Some(u)) => format!("<ssc:Real unit=\"{}\"/>", esc(u)),
        ("Real", None) => "<ssc:Real/>".into(),
        ("Enumeration", _) => "<ssc:Integer/>".into(),
        (t, _) => format!("<ssc:{t}/>"),
    };
    format!(
        "          <ssd:Connector name=\"{}\" kind=\"{kind}\">{ty}</ssd:Connector>\n",
        esc(&v.name)
    )
}

/// Parameter values the SSP sets (component, variable, value): the controller's period equal to the
/// communication step and the plant's internal step.
const SSP_PARAMETERS: &[(&str, &str, &str)] = &[
    ("controller", "control_period", "0.001"),
    ("plant", "internal_step", "0.0002"),
];

fn ssp_archive(fmus: &[(String, Vec<u8>, Desc)]) -> Result<Vec<u8>, String> {
    let (ctl, plant) = (&fmus[0].2, &fmus[1].2);
    let out_names = |d: &Desc| -> Vec<String> {
        d.vars
            .iter()
            .filter(|v| v.causality == "output")
            .map(|v| v.name.clone())
            .collect()
    };
    let (ctl_out, plant_out) = (out_names(ctl), out_names(plant));
    // Connections by name: plant output -> controller input, controller output -> plant input.
    let mut connections = Vec::new();
    for v in ctl.vars.iter().filter(|v| v.causality == "input") {
        if plant_out.contains(&v.name) {
            connections.push(("plant", "controller", v.name.clone()));
        }
    }
    for v in plant.vars.iter().filter(|v| v.causality == "input") {
        if ctl_out.contains(&v.name) {
            connections.push(("controller", "plant", v.name.clone()));
        }
    }
    if connections.is_empty() {
        return Err("the two FMUs share no signal names".into());
    }
    let mut elements = String::new();
    for ((id, _, d), (_, _, comp)) in fmus.iter().zip(MODELS) {
        let mut cons = String::new();
        for v in &d.vars {
            let connected = connections.iter().any(|(from, to, n)| {
                n == &v.name
                    && ((*from == comp && v.causality == "output")
                        || (*to == comp && v.causality == "input"))
            });
            if connected {
                cons.push_str(&connector(v, &v.causality));
            } else if v.causality == "output" {
                // Unconnected outputs are listed so that masters record them.
                cons.push_str(&connector(v, "output"));
            } else if v.causality == "parameter"
                && SSP_PARAMETERS
                    .iter()
                    .any(|(c, n, _)| *c == comp && *n == v.name)
            {
                cons.push_str(&connector(v, "parameter"));
            }
        }
        elements.push_str(&format!(
            "      <ssd:Component name=\"{comp}\" type=\"application/x-fmu-sharedlibrary\" source=\"resources/{id}.fmu\">\n        <ssd:Connectors>\n{cons}        </ssd:Connectors>\n      </ssd:Component>\n"
        ));
    }
    let mut conns = String::new();
    for (from, to, n) in &connections {
        conns.push_str(&format!(
            "      <ssd:Connection startElement=\"{from}\" startConnector=\"{n}\" endElement=\"{to}\" endConnector=\"{n}\"/>\n",
            n = esc(n)
        ));
    }
    let mut units = String::new();
    let mut seen = Vec::new();
    for (name, base) in ctl.units.iter().chain(&plant.units) {
        if seen.contains(name) {
            continue;
        }
        seen.push(name.clone());
        let attrs: String = base.iter().map(|(k, v)| format!(" {k}=\"{v}\"")).collect();
        units.push_str(&format!(
            "    <ssc:Unit name=\"{}\"><ssc:BaseUnit{attrs}/></ssc:Unit>\n",
            esc(name)
        ));
    }
    let ssd = format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" name="Quadruped" version="1.0" generationTool="spinal fmu build">
  <ssd:System name="Quadruped" description="spinal neural controller closed around the quadruped plant (sensors -> controller -> joint torques -> plant)">
    <ssd:ParameterBindings>
      <ssd:ParameterBinding source="resources/Quadruped.ssv"/>
    </ssd:ParameterBindings>
    <ssd:Elements>
{elements}    </ssd:Elements>
    <ssd:Connections>
{conns}    </ssd:Connections>
  </ssd:System>
  <ssd:Units>
{units}  </ssd:Units>
  <ssd:DefaultExperiment startTime="0.0" stopTime="5.0"/>
</ssd:SystemStructureDescription>
"#
    );
    let mut params = String::new();
    for (c, n, v) in SSP_PARAMETERS {
        params.push_str(&format!(
            "    <ssv:Parameter name=\"{c}.{n}\"><ssv:Real value=\"{v}\"/></ssv:Parameter>\n"
        ));
    }
    let ssv = format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="Quadruped">
  <ssv:Parameters>
{params}  </ssv:Parameters>
</ssv:ParameterSet>
"#
    );
    let mut z = spinal_fmi2::pack::Zip::new();
    z.add("SystemStructure.ssd", ssd.into_bytes());
    z.add("resources/Quadruped.ssv", ssv.into_bytes());
    for (id, bytes, _) in fmus {
        z.add(&format!("resources/{id}.fmu"), bytes.clone());
    }
    Ok(z.to_bytes())
}

/// Builds (or takes) the two binaries and writes `NeuralController.fmu`, `QuadrupedPlant.fmu` and `Quadruped.ssp`
/// into `out`.
pub fn build(binaries: &Binaries, out: &Path) -> Result<Packed, String> {
    let libs = match binaries {
        Binaries::Cargo { debug } => cargo_build(*debug)?,
        Binaries::Dir(dir) => find_libs(dir)?,
    };
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let date = now_utc();
    let mut fmus = Vec::new();
    let mut packed = Vec::new();
    for (lib, (_, id, _)) in libs.iter().zip(MODELS) {
        let xml = description_of(lib, &date)?;
        let d = parse(&xml)?;
        let bytes = std::fs::read(lib).map_err(|e| format!("{}: {e}", lib.display()))?;
        let fmu = fmu_archive(id, &xml, &bytes, &d);
        let path = out.join(format!("{id}.fmu"));
        std::fs::write(&path, &fmu).map_err(|e| format!("{}: {e}", path.display()))?;
        packed.push(PackedFmu {
            identifier: id,
            path,
            variables: d.vars.len(),
            guid: d.guid.clone(),
            bytes: fmu.len(),
        });
        fmus.push((id.to_string(), fmu, d));
    }
    let ssp = ssp_archive(&fmus)?;
    let path = out.join("Quadruped.ssp");
    std::fs::write(&path, &ssp).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(Packed {
        fmus: packed,
        ssp: path,
        ssp_bytes: ssp.len(),
    })
}
