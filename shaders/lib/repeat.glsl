// Repetition with spacing s per axis (0: none along that axis) and count n per axis
// (0: endless; otherwise n cells centred on the origin). Exact while the operand stays
// inside its cell; an operand that crosses its cell is seen through its neighbours: the
// generated map() evaluates the nearest cell and its neighbours out to a reach of K cells
// per axis (K from the operands' bound, a change of structure), and takes the smaller of
// that and a bound on every cell beyond.

// The point in the frame of the cell `offset` cells away from the nearest one (limited
// repetition: clamped to the cells that exist); offset 0: the nearest cell's.
vec3 opRepeatCell(vec3 p, vec3 s, vec3 n, vec3 offset) {
    vec3 on = step(1e-30, s);
    vec3 ss = mix(vec3(1.0), s, on);
    vec3 h = 0.5 * (n - 1.0);
    vec3 id_endless = round(p / ss) + offset;
    vec3 id_limited = clamp(round(p / ss + h) + offset, vec3(0.0), max(n - 1.0, 0.0)) - h;
    vec3 id = mix(id_endless, id_limited, step(0.5, n));
    return p - ss * id * on;
}
