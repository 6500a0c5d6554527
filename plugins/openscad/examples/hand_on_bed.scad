// A posed hand on the print bed, its grasp space around it as a background.
// From the repository root:
//   morphwatt scad tests/data/hand_webxr_right.obj --rig data/rigs/hand_webxr_right.rig.json \
//       --preset power --scale 1000 --hull --name hand --out build/hand
//   openscad --hardwarnings -o hand_on_bed.stl plugins/openscad/examples/hand_on_bed.scad
use <../morphwatt.scad>
use <../../../build/hand/hand.scad>

info = hand_info();
morphwatt_check(info) morphwatt_on_bed(info, center = true) {
    hand();
    morphwatt_ghost() hand_hull();
}
