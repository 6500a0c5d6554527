"""The MorphWatt macro's task panel (FreeCAD GUI, Qt through FreeCAD's PySide).

A thin form over the tested functions of :mod:`morphwatt_freecad`: every
button calls one of them on the selected Mesh object and shows its report; a
library error or a bad number becomes a message box and the panel's text,
never a traceback. The fields are remembered between runs (FreeCAD user
parameters under :data:`PARAM_PATH`). Import only with the GUI up.
"""

import math
import os

import FreeCAD
import FreeCADGui
from PySide import QtCore, QtGui

import morphwatt as mw
import morphwatt_freecad as mwfc

#: Where the task panel keeps its rig file, scales, layer height, material,
#: printer, slicer backend, slicer executable and configuration, and mask
#: resolution between runs (saved when it closes).
PARAM_PATH = "User parameter:BaseApp/Preferences/Macros/MorphWatt"


def show(macro_dir=None):
    """Open the task panel on the selected Mesh object and return it; with no
    usable selection (or no library) show a message box instead and return
    None."""
    obj, problem = mwfc.check_selection(FreeCADGui.Selection.getSelection())
    if problem:
        FreeCAD.Console.PrintWarning(problem + "\n")
        QtGui.QMessageBox.warning(FreeCADGui.getMainWindow(), "MorphWatt", problem)
        return None
    try:
        mw.library()
    except mw.MorphwattError as e:
        QtGui.QMessageBox.critical(FreeCADGui.getMainWindow(), "MorphWatt", str(e))
        return None
    panel = TaskPanel(obj, macro_dir)
    FreeCADGui.Control.showDialog(panel)
    return panel


class TaskPanel:
    """The macro's task panel on Mesh object ``obj``: rig, preset, t, scales,
    layer height, material, printer, who slices for the estimate (the
    morphwatt model, PrusaSlicer or CuraEngine, with its executable and an
    optional .ini or Cura definition),
    mask layer and resolution, joint sliders;
    buttons Pose, Grasp space, Slice, Layer mask, Estimate energy; a read-only
    output box. FreeCADGui.Control.showDialog takes it (``form``, ``accept``,
    ``reject``, ``getStandardButtons``). ``macro_dir`` is also searched for
    the default rig."""

    def __init__(self, obj, macro_dir=None):
        self.obj = obj
        self.macro_dir = macro_dir
        self.doc = obj.Document
        self.rig_info = None
        self.sliders = []
        w = QtGui.QWidget()
        w.setWindowTitle("MorphWatt: %s" % obj.Label)
        lay = QtGui.QFormLayout(w)
        self.rig = QtGui.QLineEdit(self._default_rig())
        browse = QtGui.QPushButton("...")
        browse.clicked.connect(self._browse)
        row = QtGui.QHBoxLayout()
        row.addWidget(self.rig)
        row.addWidget(browse)
        lay.addRow("Rig file", row)
        self.preset = QtGui.QComboBox()
        self.preset.currentIndexChanged.connect(self._preset_changed)
        lay.addRow("Preset", self.preset)
        self.t = QtGui.QSlider(QtCore.Qt.Horizontal)
        self.t.setRange(0, 100)
        self.t.setValue(100)
        self.t_label = QtGui.QLabel("t = 1.00")
        self.t.valueChanged.connect(lambda v: self.t_label.setText("t = %.2f" % (v / 100.0)))
        lay.addRow(self.t_label, self.t)
        self.pose_scale = QtGui.QLineEdit("1")
        self.pose_scale.setToolTip("object coordinates x scale = rig units "
                                   "(0.001 for a mm hand with a metre rig)")
        lay.addRow("Scale to rig units", self.pose_scale)
        self.print_scale = QtGui.QLineEdit("1")
        self.print_scale.setToolTip("object coordinates x scale = mm (1000 for a hand in metres)")
        lay.addRow("Scale to mm", self.print_scale)
        self.layer = QtGui.QLineEdit("0.2")
        lay.addRow("Layer height (mm)", self.layer)
        self.material = QtGui.QComboBox()
        self.material.addItems(["tpu", "pla", "petg", "abs"])
        lay.addRow("Material", self.material)
        self.printer = QtGui.QComboBox()
        self.printer.addItems(["mk3s", "cr10", "corexy"])
        lay.addRow("Printer", self.printer)
        self.backend = QtGui.QComboBox()
        for key, label in mwfc.BACKEND_LABELS.items():
            self.backend.addItem(label, key)
        self.backend.setToolTip("who slices for Estimate energy: the morphwatt model (fast), "
                                "or PrusaSlicer's or CuraEngine's command line (the exact "
                                "G-code you would print, seconds per estimate)")
        lay.addRow("Slicer", self.backend)
        self.slicer_exe = QtGui.QLineEdit("")
        self.slicer_exe.setToolTip("the slicer's executable: a path, or a name on the PATH")
        lay.addRow("Slicer executable", self.slicer_exe)
        self.slicer_ini = QtGui.QLineEdit("")
        self.slicer_ini.setToolTip("PrusaSlicer: a .ini loaded first; CuraEngine: a printer "
                                   "definition (.def.json); the panel's layer height, "
                                   "material and printer win over it")
        lay.addRow("Slicer config", self.slicer_ini)
        self.backend.currentIndexChanged.connect(self._backend_changed)
        self._backend_changed()
        self.mask_layer = QtGui.QSpinBox()
        self.mask_layer.setRange(-1, 1000000)
        self.mask_layer.setValue(-1)
        self.mask_layer.setSpecialValueText("middle")  # shown for -1
        self.mask_layer.setToolTip("layer index from the bottom (0) for Layer mask")
        lay.addRow("Mask layer", self.mask_layer)
        self.mask_res = QtGui.QSpinBox()
        self.mask_res.setRange(1, mw.MASK_MAX_RESOLUTION)
        self.mask_res.setValue(256)
        lay.addRow("Mask pixels per side", self.mask_res)
        self.joints = QtGui.QWidget()
        self.joint_layout = QtGui.QFormLayout(self.joints)
        scroll = QtGui.QScrollArea()
        scroll.setWidgetResizable(True)
        scroll.setWidget(self.joints)
        scroll.setMinimumHeight(160)
        lay.addRow("Joints (deg)", scroll)
        for text, fn in (("Pose", self.do_pose), ("Grasp space", self.do_grasp),
                         ("Slice", self.do_slice), ("Layer mask", self.do_mask),
                         ("Estimate energy", self.do_energy)):
            b = QtGui.QPushButton(text)
            b.clicked.connect(fn)
            lay.addRow(b)
        self.out = QtGui.QPlainTextEdit()
        self.out.setReadOnly(True)
        lay.addRow(self.out)
        self.rig.editingFinished.connect(self._load_rig)
        self.form = w
        self._restore()
        self._load_rig()

    # The fields the panel remembers between runs (FreeCAD user parameters,
    # PARAM_PATH), saved when the panel closes.
    def _restore(self):
        p = FreeCAD.ParamGet(PARAM_PATH)
        rig = p.GetString("RigFile", "")
        if rig and os.path.isfile(rig):
            self.rig.setText(rig)
        for key, field in (("PoseScale", self.pose_scale), ("PrintScale", self.print_scale),
                           ("LayerHeight", self.layer)):
            text = p.GetString(key, "")
            if text:
                field.setText(text)
        for key, combo in (("Material", self.material), ("Printer", self.printer)):
            i = combo.findText(p.GetString(key, ""))
            if i >= 0:
                combo.setCurrentIndex(i)
        i = self.backend.findData(p.GetString("Backend", ""))
        if i >= 0:
            self.backend.setCurrentIndex(i)
        self.slicer_exe.setText(p.GetString("SlicerExecutable", ""))
        self.slicer_ini.setText(p.GetString("SlicerConfig", ""))
        res = p.GetInt("MaskResolution", 0)
        if 1 <= res <= mw.MASK_MAX_RESOLUTION:
            self.mask_res.setValue(res)

    def _save(self):
        p = FreeCAD.ParamGet(PARAM_PATH)
        p.SetString("RigFile", self.rig.text())
        p.SetString("PoseScale", self.pose_scale.text())
        p.SetString("PrintScale", self.print_scale.text())
        p.SetString("LayerHeight", self.layer.text())
        p.SetString("Material", self.material.currentText())
        p.SetString("Printer", self.printer.currentText())
        p.SetString("Backend", self.backend_key())
        p.SetString("SlicerExecutable", self.slicer_exe.text())
        p.SetString("SlicerConfig", self.slicer_ini.text())
        p.SetInt("MaskResolution", self.mask_res.value())

    def backend_key(self):
        """The chosen backend's name for :func:`morphwatt_freecad.estimate_energy`."""
        return self.backend.itemData(self.backend.currentIndex()) or "model"

    #: Placeholders of the slicer fields per backend: (executable, config).
    SLICER_HINTS = {
        "prusaslicer": ("prusa-slicer (on the PATH)", "(none: PrusaSlicer's defaults)"),
        "curaengine": ("CuraEngine (on the PATH)", "(none: Cura's fdmprinter.def.json)"),
    }

    def _backend_changed(self, _index=None):
        key = self.backend_key()
        real = key != "model"
        self.slicer_exe.setEnabled(real)
        self.slicer_ini.setEnabled(real)
        exe, config = self.SLICER_HINTS.get(key, ("", ""))
        self.slicer_exe.setPlaceholderText(exe)
        self.slicer_ini.setPlaceholderText(config)

    def _default_rig(self):
        for d in (mwfc.default_rig_dir(), self.macro_dir):
            if d:
                p = os.path.join(d, "hand_webxr_right.rig.json")
                if os.path.isfile(p):
                    return p
        return ""

    def _browse(self):
        p, _ = QtGui.QFileDialog.getOpenFileName(self.form, "Rig file", self.rig.text(),
                                                 "Rigs (*.json)")
        if p:
            self.rig.setText(p)
            self._load_rig()

    def _load_rig(self):
        self.preset.blockSignals(True)
        self.preset.clear()
        self.preset.addItem("(joint sliders)")
        while self.joint_layout.rowCount():
            self.joint_layout.removeRow(0)
        self.sliders = []
        try:
            with mw.Rig.load(self.rig.text()) as rig:
                self.rig_info = (rig.joint_names(), rig.limits(),
                                 {p: rig.preset(p) for p in rig.preset_names()})
        except (mw.MorphwattError, ValueError, OverflowError) as e:
            self.rig_info = None
            self._say("morphwatt: rig %s: %s" % (self.rig.text(), e))
            self.preset.blockSignals(False)
            return
        names, limits, presets = self.rig_info
        self.preset.addItems(sorted(presets))
        for name, (lo, hi) in zip(names, limits):
            s = QtGui.QSlider(QtCore.Qt.Horizontal)
            # +-180 deg for a joint without limits (+-inf).
            s.setRange(*mwfc.slider_range_deg(lo, hi))
            s.setValue(0)
            label = QtGui.QLabel(name)
            self.joint_layout.addRow(label, s)
            self.sliders.append((name, s, label))
        self.preset.blockSignals(False)
        if "power" in presets:
            self.preset.setCurrentIndex(self.preset.findText("power"))

    def _preset_changed(self, _index):
        if not self.rig_info or self.preset.currentIndex() <= 0:
            return
        q = self.rig_info[2][self.preset.currentText()]
        for (_, s, _l), a in zip(self.sliders, q):
            if math.isfinite(a):
                s.setValue(int(round(math.degrees(a))))

    def _say(self, text):
        self.out.setPlainText(text)
        FreeCAD.Console.PrintMessage(text + "\n")

    def _run(self, fn):
        try:
            fn()
        except (mw.MorphwattError, ValueError) as e:
            self._say("morphwatt: %s" % e)
            QtGui.QMessageBox.warning(self.form, "MorphWatt", str(e))

    def _float(self, field, what):
        try:
            return float(field.text())
        except ValueError:
            raise ValueError("%s: %r is not a number" % (what, field.text())) from None

    def do_pose(self):
        def go():
            t = self.t.value() / 100.0
            scale = self._float(self.pose_scale, "scale to rig units")
            if self.preset.currentIndex() > 0:
                f = mwfc.pose_mesh_object(self.doc, self.obj, self.rig.text(),
                                          preset=self.preset.currentText(), t=t, scale=scale)
            else:
                q = [s.value() / 57.29577951308232 for _, s, _l in self.sliders]
                f = mwfc.pose_mesh_object(self.doc, self.obj, self.rig.text(), angles=q,
                                          t=t, scale=scale)
            self._say(f.Label2)
        self._run(go)

    def do_grasp(self):
        def go():
            preset = self.preset.currentText() if self.preset.currentIndex() > 0 else None
            r = mwfc.grasp_space_objects(self.doc, self.obj, self.rig.text(), preset=preset,
                                         scale=self._float(self.pose_scale, "scale to rig units"))
            self._say(r["hull"].Label2)
        self._run(go)

    def do_slice(self):
        def go():
            f = mwfc.slice_object(self.doc, self.obj,
                                  layer_height=self._float(self.layer, "layer height"),
                                  scale=self._float(self.print_scale, "scale to mm"))
            self._say(f.Label2)
        self._run(go)

    def do_mask(self):
        def go():
            k = self.mask_layer.value()
            f = mwfc.mask_object(self.doc, self.obj, layer=None if k < 0 else k,
                                 resolution=self.mask_res.value(),
                                 layer_height=self._float(self.layer, "layer height"),
                                 scale=self._float(self.print_scale, "scale to mm"))
            self._say(f.Label2)
        self._run(go)

    def do_energy(self):
        def go():
            rep = mwfc.estimate_energy(
                self.obj, self.material.currentText(), self.printer.currentText(),
                scale=self._float(self.print_scale, "scale to mm"),
                overrides={"layer_height_mm": self._float(self.layer, "layer height")},
                backend=self.backend_key(),
                slicer_executable=self.slicer_exe.text().strip() or None,
                slicer_config=self.slicer_ini.text().strip() or None)
            self._say(mwfc.format_energy_report(rep))
        self._run(go)

    def accept(self):
        self._save()
        FreeCADGui.Control.closeDialog()

    def reject(self):
        self._save()
        FreeCADGui.Control.closeDialog()

    def getStandardButtons(self):
        return int(QtGui.QDialogButtonBox.Close)
