"""``documentation/index.html`` of an FMU: one self-contained page, written at the
build from the same declarations as ``modelDescription.xml`` (:mod:`.packaging`).

It says what the FMU is (its model description's identity and capabilities), how to
run it (an fmpy call and a C host's command line made from its default experiment and
its own variables; what it needs from Python; what hosts are known to get wrong), what
its statuses mean, its log categories, every variable with its type, causality,
variability, unit, start value and description (and, where the build gives them, the
accepted ranges; where an output states them, the inputs and parameters it depends on
directly), and its units with their display units. The full guide is
``docs/fmu.md`` in parafmu's sources, which the FMU does not carry; the page points
there.
"""

from __future__ import annotations

from html import escape

PATH = "documentation/index.html"

#: What each status means from this binary (docs/fmu.md, "Statuses and errors", has the
#: table of every refusal).
STATUSES = (
    ("fmi2OK", "the call did what was asked; no output is ever NaN or inf after it"),
    ("fmi2Warning", "the call did what was asked, and its message (category "
                    "logStatusWarning) says what to look at"),
    ("fmi2Discard", "fmi2DoStep only: the step would leave the model's domain or got a "
                    "non-finite input. The state and outputs stay those of the start of "
                    "the step; the step may be tried again (shorter, with other inputs, "
                    "or after fmi2SetFMUstate). The message says why, with logging on or "
                    "off"),
    ("fmi2Error", "a refused parameter (at fmi2ExitInitializationMode, with the "
                  "variable's name and accepted range), a call the FMI 2.0 state machine "
                  "does not allow in the instance's state (\"illegal call sequence\"), a "
                  "variable that cannot be set, an unknown value reference, a bad "
                  "argument, a garbled FMU state, or a Python exception inside the FMU "
                  "(its text logged). The instance enters its error state: fmi2Reset, "
                  "fmi2FreeInstance, fmi2Get* and fmi2SetFMUstate are allowed"),
    ("fmi2Fatal", "never returned"),
)

STYLE = """
body { font-family: sans-serif; max-width: 72em; margin: 1em auto; padding: 0 1em;
       line-height: 1.4; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1em; }
th, td { border: 1px solid #bbb; padding: 0.15em 0.5em; text-align: left;
         vertical-align: top; }
th { background: #eee; }
td.num { text-align: right; font-family: monospace; }
code, pre { font-family: monospace; background: #f4f4f4; }
pre { padding: 0.5em; overflow-x: auto; }
"""


def start_text(variable) -> str:
    """A variable's start value as modelDescription.xml writes it ("" where it has none)."""
    if variable.start is None:
        return ""
    if variable.type == "Boolean":
        return "true" if variable.start else "false"
    if variable.type == "Integer":
        return str(int(variable.start))
    return repr(float(variable.start))


def _table(header, rows, numeric=()) -> str:
    head = ("<tr>" + "".join(f"<th>{escape(h)}</th>" for h in header) + "</tr>\n"
            if header else "")
    body = []
    for row in rows:
        attrs, cells = (row[0], row[1:]) if isinstance(row[0], dict) else ({}, row)
        tr = "".join(f' {k}="{escape(v)}"' for k, v in attrs.items())
        body.append(f"<tr{tr}>" + "".join(
            f'<td class="num">{c}</td>' if k in numeric else f"<td>{c}</td>"
            for k, c in enumerate(cells)) + "</tr>")
    return "<table>\n" + head + "\n".join(body) + "\n</table>\n"


def _code(text) -> str:
    return f"<code>{escape(str(text))}</code>"


def _python_value(variable) -> str:
    if variable.type == "Boolean":
        return "True" if variable.start else "False"
    return start_text(variable)


def index_html(slave, *, model_identifier: str, description: str, guid: str, version: str,
               default_experiment: dict, units: dict, log_categories, platform: str,
               binary_note: str, python_record: str, capabilities: dict,
               about=(), accepted: dict | None = None) -> bytes:
    """The page for ``slave``'s declarations.

    ``units``: SI unit → (base exponents, [(display unit, factor)], quantity), the
    build's table; ``capabilities``: the ``CoSimulation`` element's attributes;
    ``binary_note``: the build's line on the binary (the glibc it needs);
    ``python_record``: ``python.txt``; ``about``: further paragraphs (plain text);
    ``accepted``: variable name → its accepted range (plain text)."""
    variables = list(slave.variables)
    accepted = accepted or {}
    stop = float(default_experiment.get("stopTime", 10))
    step = float(default_experiment.get("stepSize", 0.01))
    fmu = f"{model_identifier}.fmu"
    outputs = [v for v in variables if v.causality == "output"]
    inputs = [v for v in variables if v.causality == "input"]
    parameters = [v for v in variables if v.causality == "parameter"]
    shown = [v.name for v in outputs[:2]]
    example_start = next((v for v in parameters if v.type == "Real" and v.start), None)
    start_arg = (f"\n                           start_values={{{example_start.name!r}: "
                 f"{_python_value(example_start)}}},   # the default, as an example"
                 if example_start else "")
    fmpy_example = (
        f"import fmpy\n"
        f"result = fmpy.simulate_fmu({fmu!r}, stop_time={stop!r}, output_interval={step!r},"
        f"{start_arg}\n"
        f"                           output={shown!r})\n"
        f"print(result[{shown[0]!r}][-1])" if shown else "")
    python_lines = [line for line in python_record.splitlines() if line.strip()]
    libpython = python_lines[0] if python_lines else ""

    parts = [
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n",
        f"<title>{escape(model_identifier)}: FMI 2.0 co-simulation FMU</title>\n",
        f"<style>{STYLE}</style>\n</head>\n<body>\n",
        f"<h1>{escape(model_identifier)}</h1>\n<p>{escape(description)}</p>\n",
    ]
    parts += [f"<p>{escape(text)}</p>\n" for text in about]
    facts = [
        ("FMI", "2.0, co-simulation"),
        ("model identifier", _code(model_identifier)),
        ("GUID", _code(guid)),
        ("generated by", escape(f"parafmu {version}")),
        ("binary", _code(f"binaries/{platform}/{model_identifier}.so") + ": "
         + escape(binary_note)),
        ("capabilities", ", ".join(_code(f"{k}={v}") for k, v in capabilities.items()
                                   if k != "modelIdentifier")),
        ("default experiment", escape(", ".join(f"{k} = {float(v)!r} s"
                                                for k, v in default_experiment.items()))),
        ("variables", escape(f"{len(parameters)} parameters, {len(inputs)} inputs, "
                             f"{len(outputs)} outputs")),
    ]
    parts.append(_table((), [(escape(k), v) for k, v in facts]))

    parts.append('<h2 id="running">Running it</h2>\n')
    parts.append(
        "<p>The binary keeps the FMI state machine, the variables' values and the stepping "
        "in C, and runs the model in Python, which needs numpy, scipy and numba "
        "(<code>pip install parafmu</code> brings them). In a Python host (fmpy, "
        "libcosimpy, ecospy) it uses the host's own interpreter (Python 3.10 or later). "
        "In any other host it loads the Python the FMU was built with, recorded in "
        "<code>resources/parafmu_fmu/python.txt</code>"
        + (f" ({_code(libpython)})" if libpython else "")
        + "; if that Python or its numpy or scipy is gone, fmi2Instantiate fails and says "
        "which. Nothing needs to be preloaded or set: no LD_PRELOAD, no PYTHONPATH.</p>\n")
    if fmpy_example:
        parts.append("<h3>fmpy</h3>\n<pre>" + escape(fmpy_example) + "</pre>\n")
        parts.append("<p>fmpy's <code>simulate_fmu</code> ends a run early on fmi2Discard "
                     "without raising: check the last time of the result.</p>\n")
    parts.append("<h3>C hosts</h3>\n<p>Any FMI 2.0 co-simulation host loads it as it is, "
                 "for example the Reference-FMUs' fmusim:</p>\n<pre>" + escape(
                     f"fmusim --interface-type cs --stop-time {stop:g} --output-interval "
                     f"{step:g} --output-file out.csv {fmu}") + "</pre>\n")
    parts.append("<h3>What hosts get wrong</h3>\n<ul>\n")
    parts.append(
        "<li><b>Threads: construct in one thread, step in many.</b> fmpy's "
        "<code>FMU2Slave(...)</code> (and so each <code>fmpy.simulate_fmu</code> call) "
        "changes the process's working directory to the FMU's <code>binaries/</code> "
        "folder while it loads the library. Two threads constructing at once can leave "
        "the process in that folder, and meanwhile a relative path opened in any thread "
        "resolves there. Construct the instances in one thread, one after another (or "
        "under a lock); instantiating, initialising and stepping them in many threads "
        "is safe.</li>\n")
    parts.append(
        "<li><b>fmusim 0.0.x and FMU-state files.</b> With "
        "<code>--final-fmu-state-file</code> or <code>--initial-fmu-state-file</code> "
        "fmusim passes fmi2FreeFMUstate the state itself instead of its address. This "
        "FMU recognises a state's header there, frees the state, logs a warning "
        "(logStatusWarning) and returns fmi2OK, and the run goes on.</li>\n</ul>\n")

    parts.append('<h2 id="statuses">Statuses</h2>\n')
    parts.append(_table(("status", "meaning here"),
                        [(_code(s), escape(text)) for s, text in STATUSES]))
    parts.append(
        "<p>Error and discard messages always reach the host's logger, with logging on or "
        "off; the others when logging is on for their category. Every refusal, with the "
        "message that names it, is tabulated in <code>docs/fmu.md</code>, section "
        "\"Statuses and errors\", in parafmu's sources (version "
        f"{escape(version)}).</p>\n")
    parts.append('<h2 id="log-categories">Log categories</h2>\n')
    parts.append(_table(("category", "messages"),
                        [(_code(name), escape(text)) for name, text in log_categories]))

    parts.append('<h2 id="variables">Variables</h2>\n')
    parts.append("<p>In SI units, in the model description's order (the value reference "
                 "is the number in the first column). Units are declared with display "
                 "units: <a href=\"#units\">Units</a>.</p>\n")
    for title, anchor, group in (("Parameters", "parameters", parameters),
                                 ("Inputs", "inputs", inputs), ("Outputs", "outputs", outputs)):
        if not group:
            continue
        with_ranges = any(v.name in accepted for v in group)
        with_dependencies = any(v.depends_on is not None for v in group)
        header = ("vr", "name", "type", "causality", "variability", "unit", "start",
                  "description") + (("accepted",) if with_ranges else ()) + (
                  ("depends directly on",) if with_dependencies else ())
        rows = []
        for v in group:
            row = [{"id": f"var-{v.name}"}, str(v.vr), _code(v.name), v.type, v.causality,
                   v.variability, escape(v.unit or ""), escape(start_text(v)),
                   escape(v.description)]
            if with_ranges:
                row.append(escape(accepted.get(v.name, "")))
            if with_dependencies:
                row.append("not stated (every input)" if v.depends_on is None else
                           ", ".join(_code(name) for name in v.depends_on) or "nothing")
            rows.append(tuple(row))
        parts.append(f'<h3 id="{anchor}">{title} ({len(group)})</h3>\n')
        parts.append(_table(header, rows, numeric=(0, 6)))

    used = [u for u in units if any(v.type == "Real" and v.unit == u for v in variables)]
    if used:
        parts.append('<h2 id="units">Units</h2>\n<p>Display value = factor &times; SI '
                     "value.</p>\n")
        parts.append(_table(("unit", "quantity", "SI base units", "display units (factor)"), [
            (_code(u), escape(units[u][2]),
             escape(" ".join(f"{b}^{e}" if e != 1 else b for b, e in units[u][0].items())),
             escape(", ".join(f"{name} ({factor:.12g})" for name, factor in units[u][1])))
            for u in used]))
    parts.append("</body>\n</html>\n")
    return "".join(parts).encode("utf-8")
