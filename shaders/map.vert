#version 330
// One point per height-map cell with height > 0: (i, j, height). The geometry shader makes the box.
in vec3 in_cell;
out vec3 v_cell;

void main() {
    v_cell = in_cell;
}
