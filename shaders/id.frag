#version 330
// Writes the face ID (0 for the map and the background) into an unsigned-integer target.
flat in uint v_id;
out uint out_id;

void main() {
    out_id = v_id;
}
