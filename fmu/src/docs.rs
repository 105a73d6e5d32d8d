//! `documentation/index.html`: what every variable means, with units, and how to use the FMU, rendered from the
//! variable table.

use crate::{
    description::{self, LOG_CATEGORIES},
    variables::{Causality, Start, Type, Variable, table},
};

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn start(v: &Variable) -> String {
    match &v.start {
        Start::None => String::new(),
        Start::Real(x) => format!("{x}"),
        Start::Integer(x) => format!("{x}"),
        Start::Boolean(x) => format!("{x}"),
        Start::String(s) => format!("\"{}\"", esc(s)),
    }
}

fn rows(out: &mut String, causality: Causality) {
    out.push_str("<table>\n<tr><th>name</th><th>type</th><th>vr</th><th>variability</th><th>unit</th>");
    out.push_str("<th>range</th><th>start</th><th>description</th></tr>\n");
    for v in table().vars.iter().filter(|v| v.causality == causality) {
        let (min, max) = v.range();
        let range = match (min, max) {
            (None, None) => String::new(),
            (a, b) => format!(
                "[{}, {}]",
                a.map_or("-inf".into(), |x| x.to_string()),
                b.map_or("inf".into(), |x| x.to_string())
            ),
        };
        let unit = match (v.unit(), v.declared_type.and_then(|t| t.display_unit)) {
            (Some(u), Some(d)) => format!("{u} (display {d})"),
            (Some(u), None) => u.to_string(),
            _ => String::new(),
        };
        let ty = match v.ty {
            Type::Real => "Real",
            Type::Integer => "Integer",
            Type::Boolean => "Boolean",
            Type::String => "String",
        };
        out.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{ty}</td><td>{}</td><td>{:?}</td><td>{}</td><td>{}</td><td>{}</td>\
             <td>{}</td></tr>\n",
            esc(&v.name),
            v.vr,
            v.variability,
            esc(&unit),
            esc(&range),
            start(v),
            esc(&v.description)
        ));
    }
    out.push_str("</table>\n");
}

/// The documentation page.
pub fn index_html() -> String {
    let mut out = String::new();
    out.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    out.push_str("<title>teleglove FMU</title>\n<style>body{font-family:sans-serif;max-width:70em;margin:auto}");
    out.push_str("table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px;text-align:left}");
    out.push_str("</style>\n</head>\n<body>\n<h1>teleglove: FMI 2.0 co-simulation FMU</h1>\n");
    out.push_str(&format!(
        "<p>GUID <code>{}</code>. Model identifier <code>{}</code>. Binary: <code>binaries/linux64/teleglove.so</code>.</p>\n",
        description::guid(),
        description::MODEL_IDENTIFIER
    ));
    out.push_str(
        "<p>The FMU copies an operator's hands onto a robot (Petrenko et al.): data-glove samples (raw IMU samples, \
         bend-sensor readings or pre-computed fingertips) and a VR-tracker hand pose go in; the commanded position \
         and velocity of every joint of the robot's 7-DOF arm and five-finger hand come out, with the IK status, \
         residuals, reachability and each finger's polar angle phi.</p>\n\
         <h2>How to use it</h2>\n<ol>\n\
         <li>Choose the robot (<code>robot</code>: a preset, or a robot file such as <code>robots/&lt;name&gt;.toml</code> in the resources) \
         and the glove (<code>glove.kind</code>). Only the inputs of the chosen glove kind are read.</li>\n\
         <li>Set the other parameters if the defaults do not fit: operator hand, calibration, bend polynomials, \
         limits, <code>control_period</code>. Parameters are fixed: set them before \
         <code>fmi2ExitInitializationMode</code>.</li>\n\
         <li>Calibration: by default (<code>calibration.mode = fit</code>, as <code>teleglove plan</code> does) the \
         operator holds still for the first <code>calibration.fit_duration</code> (0.1 s) of tracker poses while the \
         arm holds its home pose; then the operator's shoulder maps onto the robot's, the workspace scale is 0.85 \
         times the robot's reach over <code>calibration.operator_arm_length</code>, the mean hand pose of that time \
         maps onto the tool of a reference configuration (searched from the home pose, with margin to the joint \
         limits and singular postures), the arm moves there smoothly and follows from the next pose on (an event \
         message reports the fit; if the hand moved more than 5 cm a warning says so and the nominal calibration is \
         used). <code>nominal</code> does the same for an outstretched arm, palm down, from the start; <code>explicit</code> takes the <code>calibration.*</code> values as given.</li>\n\
         <li>Bend glove (<code>glove.kind = bend</code>): set <code>bend.calibrated = true</code> and, per finger, \
         the calibrated polynomial of its sensor: phi = c_0 + c_1 u + ... + c_5 u^5 (rad, the fingertip polar angle \
         of formula 1) with u = (reading - <code>bend.&lt;finger&gt;.centre</code>) / \
         <code>bend.&lt;finger&gt;.half_span</code>, coefficients <code>bend.&lt;finger&gt;.phi[1..6]</code> = \
         c_0..c_5 (the form of <code>teleglove_core::bend::BendPolynomial</code>, which \
         <code>teleglove_core::pipeline::fit_bend_calibration</code> fits from a calibration recording). Without \
         them <code>fmi2ExitInitializationMode</code> fails.</li>\n\
         <li>Connect the inputs of your glove kind and the tracker pose; step with any communication step size \
         (<code>canHandleVariableCommunicationStepSize</code>).</li>\n</ol>\n\
         <h2>Time and stepping</h2>\n<p><code>fmi2DoStep(t, h)</code> hands the inputs, as set before the call, to \
         the pipeline as one glove frame and one tracker pose stamped <code>t</code>, then runs one pipeline step \
         at every instant <code>startTime + k * control_period</code> in <code>(t, t + h]</code>. The outputs after \
         the call are those of the last such step, so as in every co-simulation FMU an output at <code>t + h</code> \
         reflects the inputs of <code>t</code>. Inputs are held (not interpolated) during a step.</p>\n\
         <h2>Errors</h2>\n<p>Calls outside their state, unknown value references, NULL arguments, setting \
         non-settable variables and invalid parameters return <code>fmi2Error</code> with a message. A non-finite \
         or out-of-range input returns <code>fmi2Discard</code> and is not taken (the previous value stays). Glove \
         frames or poses the pipeline rejects give <code>fmi2Warning</code>; the robot holds its last command.</p>\n\
         <h2>FMU state</h2>\n<p><code>fmi2GetFMUstate</code>/<code>fmi2SetFMUstate</code> and serialisation are \
         supported; a serialised state is self-contained (magic, format version, GUID, checksum) and can be \
         restored in another instance or process of this same FMU.</p>\n<h2>Log categories</h2>\n<ul>\n",
    );
    for (name, desc) in LOG_CATEGORIES {
        out.push_str(&format!("<li><code>{name}</code>: {}</li>\n", esc(desc)));
    }
    out.push_str("</ul>\n");
    for (title, c) in [
        ("Parameters", Causality::Parameter),
        ("Inputs", Causality::Input),
        ("Outputs", Causality::Output),
        ("Independent variable", Causality::Independent),
    ] {
        out.push_str(&format!("<h2>{title}</h2>\n"));
        rows(&mut out, c);
    }
    out.push_str("</body>\n</html>\n");
    out
}
