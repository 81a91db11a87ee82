"""The redesigned URDF: the user's file, edited.

Everything in the source URDF stays (joints, limits, visuals, collisions,
transmissions, comments, other namespaces); the redesign changes only

* each design link's ``<inertial>``: replaced by the link plus its added mass
  (combined mass, centre of mass, inertia about the new centre of mass, in the
  link's axes), a valid rigid body because both parts are;
* one ``<visual>`` per counterweight (none for mass at the solver's noise
  level that the design keeps, see ``AddedMass.negligible``): the uniform
  solid ellipsoid of the same mass, centre of mass and inertia
  (:mod:`decoupled.redesign.ellipsoid`), as Drake's ``<drake:ellipsoid>``
  (Drake's URDF parser has no plain ``<ellipsoid>``; tools other than Drake
  may ignore it), with a comment giving its mass, size, density and whether
  it fits in the envelope;
* when that ellipsoid is flat or reaches outside the envelope (the usual
  case at the optimum: point masses on the envelope's surface), also the
  point masses that realise the same moments inside the envelope
  (:mod:`decoupled.redesign.point_masses`), each marked by a sphere the size
  of a steel ball of its mass (a marker: the ball's own inertia is not in
  the model);
* the ``<decoupled:actuator_map>``, added or replaced;
* a comment at the top of ``<robot>`` saying what was done.

Numbers are written with Python's shortest round-trip ``repr``, so the file
carries the solver's design exactly.
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from decoupled.errors import InputError, ModelError
from decoupled.fileio import check_output_path, write_text
from decoupled.models.actuator_map import NAMESPACE
from decoupled.models.rigid_body import steel_sphere_radius
from decoupled.models.visuals import ADDED_MASS
from decoupled.redesign.actuator_maps import describe

DRAKE_NAMESPACE = "http://drake.mit.edu"
VISUAL_NAME = "decoupled_counterweight"
MARKER_NAME = "decoupled_counterweight_mass"
# The bundled models' colour for added mass (blue), the equivalent ellipsoid
# translucent, the buildable point masses solid.
MATERIAL_RGBA = " ".join(f"{c:g}" for c in (*ADDED_MASS.rgba[:3], 0.35))
MARKER_RGBA = " ".join(f"{c:g}" for c in ADDED_MASS.rgba)
_ROUND_OFF = 1e-12  # entries below this fraction of their scale are written as 0


def write_redesigned_urdf(result, path) -> Path:
    """Writes ``result`` (a feasible RedesignResult from a URDF) to ``path``,
    which must not be the URDF it came from."""
    path = check_output_path(path, (".urdf",))
    check_not_source(path, result.source)
    return write_text(path, redesigned_urdf_text(result))


def check_not_source(path, source) -> None:
    """InputError if writing ``path`` would replace the file ``source`` (the
    same file by name, through symbolic links or as a hard link)."""
    if source is None:
        return
    path, source = Path(path), Path(source)
    try:
        same = path.resolve() == source.resolve() or (path.exists() and
                                                      os.path.samefile(path, source))
    except OSError:
        return  # check_output_path and the loader report unreadable paths
    if same:
        raise InputError(f"cannot write {path}: it is the URDF the redesign starts from "
                         f"({source}); write the redesign to another file")


def redesigned_name(name: str) -> str:
    """The redesigned model's name: ``name`` + "_redesigned" (once)."""
    return name if name.endswith("_redesigned") else f"{name}_redesigned"


def redesigned_urdf_text(result) -> str:
    source = Path(result.source)
    raw = source.read_text(encoding="utf-8")
    prolog, epilog = _outside_root(raw)
    _register_namespaces(raw)
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    root = ET.fromstring(raw, parser=parser)
    space = _indent_unit(root)
    # A new model, so a new name: both arms can then be loaded side by side,
    # and every report says which one it is.
    root.set("name", redesigned_name(root.get("name") or source.stem))
    links = {element.get("name"): element for element in root.findall("link")}

    for added in result.added:
        if added.mass <= 0:
            continue
        link = links.get(added.link)
        if link is None:
            raise ModelError(f"{source}: no <link name=\"{added.link}\"> to put the "
                             "counterweight on")
        _replace_inertial(link, added.combined(), added.envelope.radius, space)
        if added.drawn:
            _add_counterweight(link, added, space)
        else:
            _append(link, _comment(
                f" decoupled redesign: {added.mass:.3g} kg of solver-noise mass is in this "
                "link's inertial (the design leaves check's tolerance without it); it is "
                "not drawn. "), 2, space)

    for old in [child for child in root if child.tag == f"{{{NAMESPACE}}}actuator_map"]:
        _remove(root, old)
    _append(root, _comment(" Actuator coordinates phi = T q (decoupled.models.actuator_map); "
                             "Drake ignores this element. "), 1, space)
    _append(root, _actuator_map_element(result.actuator_map), 1, space)
    _insert(root, 0, _comment(_summary(result)), 1, space)

    body = ET.tostring(root, encoding="unicode")
    if not prolog.lstrip().startswith("<?xml"):
        prolog = '<?xml version="1.0"?>\n' + prolog
    return prolog + body + (epilog if epilog.strip() else "\n")


# ---------------------------------------------------------------- content ---

def _replace_inertial(link, body, length, space) -> None:
    inertia = _clean(body.inertia, float(np.max(np.abs(body.inertia))))
    com = _clean(body.com, length)
    element = ET.Element("inertial")
    ET.SubElement(element, "origin", xyz=_triple(com), rpy="0 0 0")
    ET.SubElement(element, "mass", value=_number(body.mass))
    ET.SubElement(element, "inertia", ixx=_number(inertia[0, 0]), ixy=_number(inertia[0, 1]),
                  ixz=_number(inertia[0, 2]), iyy=_number(inertia[1, 1]),
                  iyz=_number(inertia[1, 2]), izz=_number(inertia[2, 2]))
    old = link.find("inertial")
    if old is None:
        _insert(link, 0, element, 2, space)
        return
    index = list(link).index(old)
    element.tail = old.tail
    link.remove(old)
    ET.indent(element, space=space, level=2)
    link.insert(index, element)


def _add_counterweight(link, added, space) -> None:
    ellipsoid = added.ellipsoid()
    taken = {visual.get("name") for visual in link.findall("visual")}
    name, number = VISUAL_NAME, 1
    while name in taken:
        number += 1
        name = f"{VISUAL_NAME}_{number}"
    visual = ET.Element("visual", name=name)
    center = _clean(ellipsoid.center, added.envelope.radius)
    ET.SubElement(visual, "origin", xyz=_triple(center),
                  rpy=_triple(_clean(np.array(ellipsoid.rpy()), 1.0)))
    geometry = ET.SubElement(visual, "geometry")
    a, b, c = ellipsoid.visual_semi_axes
    ET.SubElement(geometry, f"{{{DRAKE_NAMESPACE}}}ellipsoid", a=_number(a), b=_number(b),
                  c=_number(c))
    material = ET.SubElement(visual, "material", name=VISUAL_NAME)
    ET.SubElement(material, "color", rgba=MATERIAL_RGBA)
    _append(link, _comment(_counterweight_comment(added, ellipsoid)), 2, space)
    _append(link, visual, 2, space)
    taken.add(name)
    if ellipsoid.exact and ellipsoid.protrusion(added.envelope) <= 1e-9 * added.envelope.radius:
        return
    atoms = added.point_masses()
    radius = added.envelope.radius
    text = ", ".join(f"{atom.mass:.4g} kg at "
                     f"({', '.join(f'{x:.4g}' for x in _clean(atom.position, radius))}) m"
                     for atom in atoms)
    _append(link, _comment(f" The same moments as {len(atoms)} point mass(es) inside the "
                             f"envelope: {text}.\n  Each is marked by a steel sphere of its "
                             "mass (markers only: the spheres' own inertia is not part of the "
                             "design). "), 2, space)
    for k, atom in enumerate(atoms, start=1):
        marker = f"{VISUAL_NAME}_mass_{k}"
        while marker in taken:
            marker += "_"
        taken.add(marker)
        sphere = ET.Element("visual", name=marker)
        ET.SubElement(sphere, "origin", xyz=_triple(_clean(atom.position, added.envelope.radius)),
                      rpy="0 0 0")
        ET.SubElement(ET.SubElement(sphere, "geometry"), "sphere",
                      radius=_number(steel_sphere_radius(atom.mass)))
        ET.SubElement(ET.SubElement(sphere, "material", name=MARKER_NAME), "color",
                      rgba=MARKER_RGBA)
        _append(link, sphere, 2, space)


def _counterweight_comment(added, ellipsoid) -> str:
    axes = ", ".join(f"{x:.4g}" for x in ellipsoid.semi_axes)
    com = ", ".join(f"{x:.4g}" for x in _clean(added.com, added.envelope.radius))
    ball = added.envelope
    lines = [f" decoupled redesign: counterweight of {added.mass:.6g} kg, centre of mass "
             f"({com}) m in this link's frame.",
             f"  Drawn as the uniform solid ellipsoid of the same mass, centre of mass and "
             f"inertia: semi-axes ({axes}) m"]
    if ellipsoid.exact:
        lines[-1] += f", density {ellipsoid.density:.4g} kg/m^3."
    else:
        drawn = ", ".join(f"{x:.4g}" for x in ellipsoid.visual_semi_axes)
        lines[-1] += (f";\n  it is flat (point or line masses: unbounded density), so it is drawn "
                      f"with semi-axes ({drawn}) m.")
    protrusion = ellipsoid.protrusion(ball)
    where = (f"ball of radius {ball.radius:.4g} m at "
             f"({', '.join(f'{x:.4g}' for x in ball.center)}) m")
    if protrusion > 1e-9 * ball.radius:
        lines.append(f"  The mass itself lies in the envelope ({where}), but this "
                     f"equivalent ellipsoid reaches {protrusion:.4g} m outside it. ")
    else:
        lines.append(f"  It lies inside the envelope ({where}). ")
    return "\n".join(lines)


def _actuator_map_element(actuator_map) -> ET.Element:
    element = ET.Element(f"{{{NAMESPACE}}}actuator_map")
    for name, row in zip(actuator_map.names, actuator_map.matrix):
        actuator = ET.SubElement(element, f"{{{NAMESPACE}}}actuator", name=name)
        for joint, coefficient in zip(actuator_map.joint_names, row):
            if coefficient != 0:
                ET.SubElement(actuator, f"{{{NAMESPACE}}}joint", name=joint,
                              coefficient=_number(coefficient))
    return element


def _summary(result) -> str:
    added = [a for a in result.added if a.mass > 0]
    lines = [" Redesigned by `decoupled redesign` (decoupled.redesign) for dynamic decoupling:",
             f"  objective: {result.objective}; total added mass {result.total_added_mass:.6g} kg"
             + (f" ({', '.join(f'{a.link} {a.mass:.4g} kg' for a in added)})" if added else ""),
             "  actuator inertias (kg m^2): "
             + ", ".join(f"{n} {i:.6g}" for n, i in zip(result.actuator_map.names,
                                                       result.actuator_inertias)),
             "  actuator map: " + "; ".join(describe(result.actuator_map))]
    if result.warnings:
        lines.append(f"  warning: the added mass is {result.added_mass_ratio:.3g} times the "
                     f"arm's own moving mass ({result.moving_mass:.4g} kg): larger envelopes "
                     "need less")
    if added:
        lines.append("  The <inertial> of each link below includes its counterweight; the "
                     "counterweights are drawn as visuals named decoupled_counterweight*. ")
    else:
        lines.append("  With this actuator map no mass is needed: the arm is decoupled as it "
                     "is. ")
    return "\n".join(lines)


# ------------------------------------------------------------- formatting ---

def _comment(text: str) -> ET.Element:
    """An XML comment of ``text``, which may hold user names: XML forbids
    "--" inside a comment and a "-" at its end, so those become "- -"."""
    while "--" in text:
        text = text.replace("--", "- -")
    if text.endswith("-"):
        text += " "
    return ET.Comment(text)


def _number(value: float) -> str:
    value = float(value)
    return "0" if value == 0 else repr(value)


def _triple(values) -> str:
    return " ".join(_number(v) for v in values)


def _clean(values, scale: float) -> np.ndarray:
    values = np.array(values, dtype=float)
    values[np.abs(values) < _ROUND_OFF * scale] = 0.0
    return values


# ------------------------------------------------------------------- XML ---

_MISC = re.compile(r"\s*(<\?.*?\?>|<!--.*?-->|<!DOCTYPE[^>]*>)", re.DOTALL)


def _outside_root(raw: str) -> tuple[str, str]:
    """The text before the root element (declaration, comments) and after it."""
    position = 0
    while True:
        match = _MISC.match(raw, position)
        if not match:
            break
        position = match.end()
    whitespace = re.match(r"\s*", raw[position:]).end()
    prolog = raw[:position + whitespace]
    end = raw.rfind("</robot>")
    epilog = raw[end + len("</robot>"):] if end >= 0 else "\n"
    return prolog, epilog


def _register_namespaces(raw: str) -> None:
    """Keeps the source's namespace prefixes (ElementTree would write ns0...)."""
    ET.register_namespace("decoupled", NAMESPACE)
    ET.register_namespace("drake", DRAKE_NAMESPACE)
    from io import StringIO

    for _, (prefix, uri) in ET.iterparse(StringIO(raw), events=("start-ns",)):
        if prefix and not re.match(r"ns\d+$", prefix) and uri not in (NAMESPACE,
                                                                      DRAKE_NAMESPACE):
            ET.register_namespace(prefix, uri)


def _indent_unit(root) -> str:
    text = root.text or "\n  "
    unit = text.rsplit("\n", 1)[-1]
    return unit if unit.strip() == "" and unit else "  "


def _append(parent, element, depth: int, space: str) -> None:
    _insert(parent, len(parent), element, depth, space)


def _insert(parent, index: int, element, depth: int, space: str) -> None:
    """Inserts ``element`` (at nesting ``depth``) with matching indentation."""
    inner = "\n" + space * depth
    if len(element):
        ET.indent(element, space=space, level=depth)
    children = list(parent)
    if not children:
        parent.text = inner
        element.tail = "\n" + space * (depth - 1)
    elif index >= len(children):
        element.tail = children[-1].tail
        children[-1].tail = inner
    else:
        element.tail = inner
        if index == 0:
            parent.text = inner
        else:
            children[index - 1].tail = inner
    parent.insert(index, element)


def _remove(parent, element) -> None:
    children = list(parent)
    index = children.index(element)
    if index > 0 and index == len(children) - 1:
        children[index - 1].tail = element.tail
    parent.remove(element)
