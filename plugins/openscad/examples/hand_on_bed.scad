// A posed hand on the print bed, its grasp space around it as a background.
// From the repository root:
//   morphwatt scad tests/data/hand_webxr_right.obj --rig data/rigs/hand_webxr_right.rig.json \
//       --preset power --hull --name hand --out build/hand
//   openscad --hardwarnings -o build/hand_on_bed.stl plugins/openscad/examples/hand_on_bed.scad
// (the rig is in metres: scad scales it to mm by itself). hand() is the posed
// hand, hand_hull() its grasp space, hand_info() every parameter scad wrote.
use <../morphwatt.scad>
use <../../../build/hand/hand.scad>

info = hand_info();
morphwatt_check(info) morphwatt_on_bed(info, center = true) {
    hand();
    morphwatt_ghost() hand_hull();
}
