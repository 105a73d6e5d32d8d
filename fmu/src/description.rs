//! Renders `modelDescription.xml` from the variable table with the typed FMI 2.0 schema of `fmi-schema`, and
//! derives the GUID from it.
//!
//! The GUID is the first 128 bits of SHA-256 over the XML rendered with an empty `guid` attribute, formatted as
//! a UUID without braces. The binary renders the same XML at load time, so the GUID it checks in
//! `fmi2Instantiate` can never differ from the one in the packaged `modelDescription.xml`.
//!
//! Where `fmi-schema` 0.8 falls short, the renderer patches its output, and says so here:
//! - its FMI 2.0 `<String/>` element has no `start` attribute, so the start value of each String variable is
//!   written into its element after serialising ([`add_string_starts`]);
//! - it writes `UnitDefinitions` and `TypeDefinitions` after `LogCategories` and `DefaultExperiment`, against the
//!   XSD's order, so those two sections are serialised on their own and moved in front;
//! - it always writes `<Derivatives/>`, which the XSD rejects when empty, so the empty element is removed.

use std::sync::LazyLock;

use fmi_schema::fmi2 as schema;
use sha2::{Digest, Sha256};

use crate::variables::{self, Causality, Initial, Start, Type, Variability, VariableTable, table};

/// The model identifier: the shared library's name and the FMU's file name.
pub const MODEL_IDENTIFIER: &str = "teleglove";

/// The log categories of the FMU, in the standard names of FMI 2.0 §2.2.4, with descriptions.
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    ("logEvents", "Lifecycle events: instantiation, initialization, parameters applied, state restored."),
    ("logStatusWarning", "Calls that returned fmi2Warning: rejected glove frames or tracker poses."),
    ("logStatusDiscard", "Calls that returned fmi2Discard: non-finite or out-of-range input values."),
    ("logStatusError", "Calls that returned fmi2Error: illegal call sequences, bad arguments, invalid parameters."),
    ("logStatusFatal", "Calls that returned fmi2Fatal."),
    ("logAll", "Every FMI call with its arguments."),
];

/// The preferred communication step size of the default experiment, s.
pub const DEFAULT_STEP_SIZE_S: f64 = 0.01;
/// The stop time of the default experiment, s.
pub const DEFAULT_STOP_TIME_S: f64 = 5.0;

/// The rendered model description and its GUID, computed once per process.
struct Rendered {
    xml: String,
    guid: String,
}

static RENDERED: LazyLock<Rendered> = LazyLock::new(|| {
    let unguided = render_with_guid(table(), "");
    let guid = guid_of(&unguided);
    let xml = render_with_guid(table(), &guid);
    Rendered { xml, guid }
});

/// The full `modelDescription.xml`, with its GUID.
pub fn model_description_xml() -> &'static str {
    &RENDERED.xml
}

/// The GUID of this build (the `guid` attribute of `modelDescription.xml`).
pub fn guid() -> &'static str {
    &RENDERED.guid
}

/// The GUID derived from an XML rendered with an empty `guid` attribute.
fn guid_of(xml: &str) -> String {
    let digest = Sha256::digest(xml.as_bytes());
    let h: String = digest[..16].iter().map(|b| format!("{b:02x}")).collect();
    format!("{}-{}-{}-{}-{}", &h[0..8], &h[8..12], &h[12..16], &h[16..20], &h[20..32])
}

fn causality(c: Causality) -> schema::Causality {
    match c {
        Causality::Parameter => schema::Causality::Parameter,
        Causality::Input => schema::Causality::Input,
        Causality::Output => schema::Causality::Output,
        Causality::Independent => schema::Causality::Independent,
    }
}

fn variability(v: Variability) -> schema::Variability {
    match v {
        Variability::Fixed => schema::Variability::Fixed,
        Variability::Tunable => schema::Variability::Tunable,
        Variability::Discrete => schema::Variability::Discrete,
        Variability::Continuous => schema::Variability::Continuous,
    }
}

fn initial(i: Initial) -> schema::Initial {
    match i {
        Initial::Exact => schema::Initial::Exact,
        Initial::Calculated => schema::Initial::Calculated,
    }
}

fn model(t: &VariableTable, guid: &str) -> schema::Fmi2ModelDescription {
    let units = variables::UNITS
        .iter()
        .map(|u| schema::Fmi2Unit {
            name: u.name.into(),
            base_unit: Some(schema::BaseUnit {
                kg: (u.kg != 0).then_some(u.kg),
                m: (u.m != 0).then_some(u.m),
                s: (u.s != 0).then_some(u.s),
                a: (u.a != 0).then_some(u.a),
                rad: (u.rad != 0).then_some(u.rad),
                factor: (u.factor != 1.0).then_some(u.factor),
                ..Default::default()
            }),
            display_unit: u
                .display
                .iter()
                .map(|(name, factor)| schema::DisplayUnit {
                    name: (*name).into(),
                    factor: Some(*factor),
                    offset: None,
                    inverse: None,
                })
                .collect(),
        })
        .collect();
    let types = variables::types::ALL
        .iter()
        .map(|d| schema::SimpleType {
            name: d.name.into(),
            description: None,
            elem: match d.base {
                Type::Real => schema::SimpleTypeElement::Real(schema::RealAttributes {
                    quantity: d.quantity.map(Into::into),
                    unit: d.unit.map(Into::into),
                    display_unit: d.display_unit.map(Into::into),
                    min: d.min,
                    max: d.max,
                    ..Default::default()
                }),
                Type::Integer => schema::SimpleTypeElement::Integer(schema::IntegerAttributes {
                    quantity: d.quantity.map(Into::into),
                    min: d.min,
                    max: d.max,
                }),
                Type::Boolean => schema::SimpleTypeElement::Boolean,
                Type::String => schema::SimpleTypeElement::String,
            },
        })
        .collect();
    let variables = t
        .vars
        .iter()
        .map(|v| {
            let declared_type = v.declared_type.map(|d| d.name.to_string());
            let elem = match (&v.ty, &v.start) {
                (Type::Real, start) => schema::ScalarVariableElement::Real(schema::Real {
                    declared_type,
                    start: if let Start::Real(x) = start { Some(*x) } else { None },
                    ..Default::default()
                }),
                (Type::Integer, start) => schema::ScalarVariableElement::Integer(schema::Integer {
                    declared_type,
                    start: if let Start::Integer(x) = start { Some(*x) } else { None },
                }),
                (Type::Boolean, start) => schema::ScalarVariableElement::Boolean(schema::Boolean {
                    declared_type,
                    start: if let Start::Boolean(x) = start { Some(*x) } else { None },
                }),
                (Type::String, _) => schema::ScalarVariableElement::String,
            };
            schema::ScalarVariable {
                name: v.name.clone(),
                value_reference: v.vr,
                description: Some(v.description.clone()),
                causality: causality(v.causality),
                variability: Some(variability(v.variability)),
                initial: v.initial.map(initial),
                elem,
            }
        })
        .collect();
    let unknowns = |indices: Vec<u32>| {
        indices
            .into_iter()
            .map(|index| schema::Fmi2VariableDependency { index, ..Default::default() })
            .collect::<Vec<_>>()
    };
    schema::Fmi2ModelDescription {
        fmi_version: "2.0".into(),
        model_name: "teleglove".into(),
        guid: guid.into(),
        description: Some(
            "Copies an operator's hands onto a robot: data-glove and VR-tracker samples in, commanded joint \
             positions and velocities of a 7-DOF arm and a five-finger hand out (Petrenko et al.)."
                .into(),
        ),
        author: Some("teleglove developers".into()),
        version: Some(env!("CARGO_PKG_VERSION").into()),
        copyright: None,
        license: Some(env!("CARGO_PKG_LICENSE").into()),
        generation_tool: Some(format!("teleglove-fmu {}", env!("CARGO_PKG_VERSION"))),
        generation_date_and_time: None,
        variable_naming_convention: Some("structured".into()),
        number_of_event_indicators: Some(0),
        model_exchange: None,
        co_simulation: Some(schema::CoSimulation {
            model_identifier: MODEL_IDENTIFIER.into(),
            needs_execution_tool: Some(false),
            can_handle_variable_communication_step_size: Some(true),
            can_interpolate_inputs: Some(false),
            max_output_derivative_order: Some(0),
            can_run_asynchronuously: Some(false),
            can_be_instantiated_only_once_per_process: Some(false),
            can_not_use_memory_management_functions: Some(true),
            can_get_and_set_fmu_state: Some(true),
            can_serialize_fmu_state: Some(true),
            provides_directional_derivative: Some(false),
            source_files: None,
        }),
        log_categories: Some(schema::LogCategories {
            categories: LOG_CATEGORIES
                .iter()
                .map(|(name, desc)| schema::Category { name: (*name).into(), description: Some((*desc).into()) })
                .collect(),
        }),
        default_experiment: Some(schema::DefaultExperiment {
            start_time: Some(0.0),
            stop_time: Some(DEFAULT_STOP_TIME_S),
            tolerance: None,
            step_size: Some(DEFAULT_STEP_SIZE_S),
        }),
        unit_definitions: Some(schema::UnitDefinitions { units }),
        type_definitions: Some(schema::TypeDefinitions { types }),
        model_variables: schema::ModelVariables { variables },
        model_structure: schema::ModelStructure {
            outputs: schema::Outputs { unknowns: unknowns(t.output_indices()) },
            derivatives: schema::Derivatives::default(),
            initial_unknowns: schema::InitialUnknowns { unknowns: unknowns(t.initial_unknown_indices()) },
        },
    }
}

/// Renders the model description of `t` with the given GUID, as indented XML.
fn render_with_guid(t: &VariableTable, guid: &str) -> String {
    let mut md = model(t, guid);
    // fmi-schema 0.8 writes the children of fmiModelDescription in its struct's field order, which puts
    // UnitDefinitions and TypeDefinitions after LogCategories and DefaultExperiment; the FMI 2.0 XSD wants them
    // before. They are serialised on their own and moved in front of LogCategories.
    let units = md.unit_definitions.take().map(|u| fmi_schema::serialize(&u, true));
    let types = md.type_definitions.take().map(|t| fmi_schema::serialize(&t, true));
    let flat = fmi_schema::serialize(&md, true).expect("the model description serialises");
    let definitions: String =
        [units, types].into_iter().flatten().map(|r| r.expect("the unit and type definitions serialise")).collect();
    let at = flat.find("<LogCategories>").expect("the log categories are rendered");
    let flat = format!("{}{definitions}{}", &flat[..at], &flat[at..]);
    let flat = add_string_starts(t, &flat);
    // An empty <Derivatives/> is not valid against the FMI 2.0 XSD (it needs at least one Unknown), and
    // fmi-schema always writes the element.
    let flat = flat.replace("<Derivatives/>", "");
    format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{}", indent(&flat))
}

/// Writes the start value of every String variable into its `<String/>` element, which fmi-schema 0.8 cannot
/// express.
fn add_string_starts(t: &VariableTable, xml: &str) -> String {
    let mut out = String::with_capacity(xml.len() + 256);
    let mut rest = xml;
    for v in t.vars.iter().filter(|v| v.ty == Type::String) {
        let Start::String(start) = &v.start else { continue };
        let anchor = format!("name=\"{}\"", escape(&v.name));
        let at = rest.find(&anchor).expect("every String variable is rendered");
        let elem = rest[at..].find("<String/>").expect("a String variable has a <String/> element") + at;
        out.push_str(&rest[..elem]);
        out.push_str(&format!("<String start=\"{}\"/>", escape(start)));
        rest = &rest[elem + "<String/>".len()..];
    }
    out.push_str(rest);
    out
}

/// XML attribute escaping.
fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// Puts every element on its own line, indented by depth, so the committed file diffs well.
///
/// hard-xml writes no whitespace between elements and escapes `<` and `>` in attribute values, so every `<`
/// starts a tag.
fn indent(flat: &str) -> String {
    let mut out = String::with_capacity(flat.len() * 2);
    let mut depth = 0usize;
    for piece in flat.split_inclusive('>') {
        let tag = piece.trim();
        if tag.is_empty() {
            continue;
        }
        let closing = tag.starts_with("</");
        let self_closing = tag.ends_with("/>");
        if closing {
            depth = depth.saturating_sub(1);
        }
        out.push_str(&"  ".repeat(depth));
        out.push_str(tag);
        out.push('\n');
        if !closing && !self_closing {
            depth += 1;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The committed `modelDescription/modelDescription.xml` equals a fresh rendering. Run
    /// `cargo xtask fmu --update-model-description` (or set `UPDATE_MODEL_DESCRIPTION=1`) to regenerate it.
    #[test]
    fn committed_model_description_is_up_to_date() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../modelDescription/modelDescription.xml");
        let fresh = model_description_xml();
        if std::env::var_os("UPDATE_MODEL_DESCRIPTION").is_some() {
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(&path, fresh).unwrap();
        }
        let committed = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            committed == fresh,
            "modelDescription/modelDescription.xml drifted from the variable table: run `cargo xtask fmu --update-model-description`"
        );
    }

    #[test]
    fn parses_back_with_the_same_structure() {
        let xml = model_description_xml();
        let md: schema::Fmi2ModelDescription = fmi_schema::deserialize(xml).expect("parses");
        let t = table();
        assert_eq!(md.guid, guid());
        assert_eq!(md.model_variables.variables.len(), t.vars.len());
        for (sv, v) in md.model_variables.variables.iter().zip(&t.vars) {
            assert_eq!(sv.name, v.name);
            assert_eq!(sv.value_reference, v.vr);
        }
        let outputs: Vec<u32> = md.model_structure.outputs.unknowns.iter().map(|u| u.index).collect();
        assert_eq!(outputs, t.output_indices());
        let initial: Vec<u32> = md.model_structure.initial_unknowns.unknowns.iter().map(|u| u.index).collect();
        assert_eq!(initial, t.initial_unknown_indices());
        assert!(xml.contains("<String start=\"paper\"/>"));
    }

    #[test]
    fn guid_is_derived_from_the_xml() {
        let t = table();
        let g = guid_of(&render_with_guid(t, ""));
        assert_eq!(g, guid());
        assert_eq!(g.len(), 36);
        // Any change of the table changes the GUID.
        let mut changed = t.clone();
        changed.vars[1].description.push('!');
        assert_ne!(guid_of(&render_with_guid(&changed, "")), g);
    }
}
