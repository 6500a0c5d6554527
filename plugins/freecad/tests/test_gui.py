"""GUI smoke test of MorphWatt.FCMacro: FreeCAD's main window on Qt's offscreen
platform, the macro run on a selection, its task panel's buttons clicked.

    QT_QPA_PLATFORM=offscreen MORPHWATT_LIB=target/release/libmorphwatt.so \
    freecadcmd -c "__file__='plugins/freecad/tests/test_gui.py'
    exec(open(__file__).read())"

Message boxes are replaced by a recorder (a modal box would block). Checks: no
selection and a Part box give the friendly warning and no panel; on the hand
mesh the panel opens with the rig's presets and 20 joint sliders, and Pose,
Grasp space, Slice, Layer mask and Estimate energy add the expected objects or
report; with PrusaSlicer as the slicer, a missing executable is a message naming
it and the real one gives its G-code's report, and so does CuraEngine; a rig without joint limits loads
with sliders of +-180 degrees; a second run remembers the fields of the first.
Prints "MORPHWATT_FREECAD_TEST PASS" last when every check passed.
"""

import json
import os
import sys
import tempfile

_HERE = os.path.dirname(os.path.abspath(__file__))
PLUGIN = os.path.dirname(_HERE)
REPO = os.path.normpath(os.path.join(PLUGIN, "..", ".."))
sys.path.insert(0, PLUGIN)

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402

FreeCADGui.showMainWindow()

import Mesh  # noqa: E402
from PySide import QtGui  # noqa: E402

MACRO = os.path.join(PLUGIN, "MorphWatt.FCMacro")
HAND = os.path.join(REPO, "tests", "data", "hand_webxr_right.obj")
RIG = os.path.join(REPO, "data", "rigs", "hand_webxr_right.rig.json")

_failures = []
_checks = [0]
_boxes = []


def check(cond, what):
    _checks[0] += 1
    print("MORPHWATT_FREECAD_TEST %s %s" % ("ok  " if cond else "FAIL", what))
    if not cond:
        _failures.append(what)


def _record(kind):
    def box(parent, title, text, *args, **kwargs):
        _boxes.append((kind, text))
        return QtGui.QMessageBox.Ok
    return box


QtGui.QMessageBox.warning = _record("warning")
QtGui.QMessageBox.critical = _record("critical")
QtGui.QMessageBox.information = _record("information")


def run_macro():
    """Run the macro as FreeCAD's macro menu does; returns its task panel or None."""
    ns = {"__file__": MACRO, "__name__": "__main__"}
    exec(compile(open(MACRO).read(), MACRO, "exec"), ns)
    return ns["PANEL"]


def button(panel, text):
    return [b for b in panel.form.findChildren(QtGui.QPushButton) if b.text() == text][0]


def main():
    check(FreeCAD.GuiUp, "FreeCAD GUI is up (offscreen)")
    # A main window opened from freecadcmd has no workbench active
    # ("NoneWorkbench") and so no task view to take the dialog; a FreeCAD
    # session always has one. Users run the macro on a mesh, from Mesh Design.
    FreeCADGui.activateWorkbench("MeshWorkbench")
    doc = FreeCAD.newDocument("MorphwattGui")
    hand = doc.addObject("Mesh::Feature", "Hand")
    hand.Mesh = Mesh.Mesh(HAND)
    box = doc.addObject("Part::Box", "Box")
    doc.recompute()

    # Start from the defaults: the panel remembers its fields between runs.
    FreeCAD.ParamGet("User parameter:BaseApp/Preferences/Macros").RemGroup("MorphWatt")
    FreeCADGui.Selection.clearSelection()
    panel = run_macro()
    check(panel is None and _boxes and "nothing is selected" in _boxes[-1][1],
          "no selection: a warning box, no panel (%r)" % (_boxes[-1:],))
    FreeCADGui.Selection.addSelection(box)
    del _boxes[:]
    panel = run_macro()
    check(panel is None and _boxes and "not a Mesh object" in _boxes[-1][1],
          "Part box selected: a warning box, no panel (%r)" % (_boxes[-1:],))

    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(hand)
    del _boxes[:]
    panel = run_macro()
    QtGui.QApplication.processEvents()
    check(panel is not None and FreeCADGui.Control.activeDialog(), "hand selected: task panel open")
    presets = [panel.preset.itemText(i) for i in range(panel.preset.count())]
    check("power" in presets and panel.preset.currentText() == "power",
          "panel lists the rig's presets, power chosen (%s)" % presets)
    check(len(panel.sliders) == 20, "panel has 20 joint sliders")
    index_mcp = [s for name, s, _l in panel.sliders if name == "index.mcp_flexion"][0]
    check(index_mcp.value() > 0, "the power preset set the sliders (index.mcp_flexion %d deg)"
          % index_mcp.value())

    before = len(doc.Objects)
    button(panel, "Pose").click()
    posed = doc.Objects[before:] if len(doc.Objects) > before else []
    check(len(posed) == 1 and posed[0].TypeId == "Mesh::Feature"
          and posed[0].Mesh.CountPoints == hand.Mesh.CountPoints,
          "Pose adds one Mesh::Feature")
    check(not _boxes, "Pose: no error box (%r)" % _boxes)

    panel.preset.setCurrentIndex(0)  # joint sliders
    before = len(doc.Objects)
    button(panel, "Pose").click()
    check(len(doc.Objects) == before + 1 and "angles" in doc.Objects[-1].Label,
          "Pose from the joint sliders adds a mesh (%s)" % doc.Objects[-1].Label)

    before = len(doc.Objects)
    button(panel, "Grasp space").click()
    new = doc.Objects[before:]
    check(len(new) == 2 and new[0].TypeId == "Part::Feature" and new[1].TypeId == "Mesh::Feature",
          "Grasp space adds the ellipsoids compound and the hull")

    panel.print_scale.setText("1000")
    panel.layer.setText("2")
    before = len(doc.Objects)
    button(panel, "Slice").click()
    new = doc.Objects[before:]
    check(len(new) == 1 and len(new[0].Shape.Wires) > 10, "Slice adds a compound of layer wires")

    before = len(doc.Objects)
    panel.mask_res.setValue(32)
    button(panel, "Layer mask").click()
    new = doc.Objects[before:]
    check(len(new) == 1 and new[0].TypeId == "Image::ImagePlane"
          and os.path.isfile(new[0].ImageFile) and "mask" in panel.out.toPlainText(),
          "Layer mask adds an image plane of the middle layer (%s)" % panel.out.toPlainText())
    panel.mask_layer.setValue(5000)
    button(panel, "Layer mask").click()
    check(_boxes and "layer 5000" in _boxes[-1][1],
          "a layer beyond the slice becomes a message (%r)" % (_boxes[-1:],))
    del _boxes[:]

    panel.layer.setText("0.3")
    button(panel, "Estimate energy").click()
    text = panel.out.toPlainText()
    check("kWh" in text and "hot end" in text, "Estimate energy shows the report")
    check(not _boxes, "no error box so far (%r)" % _boxes)

    # PrusaSlicer as the backend: the executable field is enabled, a missing
    # executable becomes a message naming it, the real one gives its G-code's report.
    check(not panel.slicer_exe.isEnabled(), "the slicer executable is off for the model")
    panel.backend.setCurrentIndex(panel.backend.findData("prusaslicer"))
    check(panel.slicer_exe.isEnabled() and panel.slicer_ini.isEnabled(),
          "choosing PrusaSlicer enables its executable and config fields")
    missing = os.path.join(tempfile.mkdtemp(prefix="mw_fc_gui_"), "no-such-prusa-slicer")
    panel.slicer_exe.setText(missing)
    button(panel, "Estimate energy").click()
    check(_boxes and missing in _boxes[-1][1] and "apt-get install prusa-slicer" in _boxes[-1][1]
          and missing in panel.out.toPlainText(),
          "a missing slicer becomes a message naming it (%r)" % (_boxes[-1:],))
    os.rmdir(os.path.dirname(missing))
    del _boxes[:]
    panel.slicer_exe.setText("")
    button(panel, "Estimate energy").click()
    text = panel.out.toPlainText()
    check("(PrusaSlicer)" in text and "kWh" in text and not _boxes,
          "Estimate energy with PrusaSlicer shows its G-code's report (%r, %r)"
          % (text[:120], _boxes))
    # CuraEngine, the Slicer choice's third entry: its own placeholders, and
    # the real one's report (Cura's definitions from $MORPHWATT_CURA_DEFS).
    panel.backend.setCurrentIndex(panel.backend.findData("curaengine"))
    check(panel.backend_key() == "curaengine" and panel.slicer_exe.isEnabled()
          and "CuraEngine" in panel.slicer_exe.placeholderText()
          and ".def.json" in panel.slicer_ini.placeholderText(),
          "choosing CuraEngine names it in the slicer fields")
    button(panel, "Estimate energy").click()
    text = panel.out.toPlainText()
    check("(CuraEngine)" in text and "kWh" in text and not _boxes,
          "Estimate energy with CuraEngine shows its G-code's report (%r, %r)"
          % (text[:120], _boxes))
    panel.backend.setCurrentIndex(panel.backend.findData("prusaslicer"))
    panel.backend.setCurrentIndex(panel.backend.findData("model"))

    panel.print_scale.setText("1")  # a 0.2 mm hand cannot take 0.3 mm layers
    button(panel, "Slice").click()
    check(_boxes and "morphwatt" in panel.out.toPlainText(),
          "a library error becomes a message box and panel text (%r)" % (_boxes[-1:],))
    panel.layer.setText("abc")
    del _boxes[:]
    button(panel, "Estimate energy").click()
    check(_boxes and "not a number" in _boxes[-1][1], "a bad number becomes a message box")
    # A rig whose joints have no limits (allowed: mw_rig_limits gives +-inf):
    # the sliders span +-180 degrees, and no exception escapes the panel.
    with open(RIG) as f:
        rig = json.load(f)
    for finger in rig["fingers"]:
        for joint in finger["joints"]:
            joint.pop("limits", None)
    free_rig = os.path.join(tempfile.mkdtemp(prefix="mw_fc_gui_"), "free.rig.json")
    with open(free_rig, "w") as f:
        json.dump(rig, f)
    del _boxes[:]
    panel.out.setPlainText("")
    panel.rig.setText(free_rig)
    try:
        panel._load_rig()
        raised = None
    except Exception as e:  # noqa: BLE001 - FreeCAD would show this as a traceback
        raised = "%s: %s" % (type(e).__name__, e)
    check(raised is None, "a rig without limits loads in the panel (%s)" % raised)
    ranges = {(s.minimum(), s.maximum()) for _n, s, _l in panel.sliders}
    check(len(panel.sliders) == 20 and ranges == {(-180, 180)},
          "joints without limits get sliders of -180..180 deg (%s)" % sorted(ranges))
    check("morphwatt" not in panel.out.toPlainText() and not _boxes,
          "no error for a rig without limits (%r)" % panel.out.toPlainText()[:200])
    panel.rig.setText(RIG)
    panel._load_rig()
    check(len(panel.sliders) == 20 and index_mcp is not None, "the webxr rig loads again")

    panel.reject()
    check(not FreeCADGui.Control.activeDialog(), "Close closes the panel")

    # The next run remembers the rig, scales, layer height, material, printer and
    # mask resolution of the last one.
    panel = run_macro()
    QtGui.QApplication.processEvents()
    panel.rig.setText(free_rig)
    panel._load_rig()
    for field, text in ((panel.pose_scale, "0.001"), (panel.print_scale, "1000"),
                        (panel.layer, "0.25")):
        field.setText(text)
    panel.material.setCurrentIndex(panel.material.findText("petg"))
    panel.printer.setCurrentIndex(panel.printer.findText("cr10"))
    panel.mask_res.setValue(48)
    panel.backend.setCurrentIndex(panel.backend.findData("prusaslicer"))
    panel.slicer_exe.setText("/opt/prusa/prusa-slicer")
    panel.reject()
    panel = run_macro()
    QtGui.QApplication.processEvents()
    got = (panel.rig.text(), panel.pose_scale.text(), panel.print_scale.text(),
           panel.layer.text(), panel.material.currentText(), panel.printer.currentText(),
           panel.mask_res.value(), len(panel.sliders), panel.backend_key(),
           panel.slicer_exe.text(), panel.slicer_exe.isEnabled())
    check(got == (free_rig, "0.001", "1000", "0.25", "petg", "cr10", 48, 20, "prusaslicer",
                  "/opt/prusa/prusa-slicer", True),
          "the panel remembers its fields from the last run (%s)" % (got,))
    panel.reject()
    os.remove(free_rig)
    panel = run_macro()
    QtGui.QApplication.processEvents()
    check(panel.rig.text() == RIG and len(panel.sliders) == 20,
          "a remembered rig file that is gone falls back to the default rig (%s)"
          % panel.rig.text())
    panel.reject()
    FreeCAD.ParamGet("User parameter:BaseApp/Preferences/Macros").RemGroup("MorphWatt")


main()
if _failures:
    print("MORPHWATT_FREECAD_TEST FAILED %d of %d checks" % (len(_failures), _checks[0]))
    raise SystemExit(1)
print("MORPHWATT_FREECAD_TEST PASS (%d checks)" % _checks[0])
