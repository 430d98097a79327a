// Instanced programs (addon/core/instanced.py): one function per shape, objects as data. A
// range texel (first, count, tile slot, cell slot) says where a context's members of one shape
// are in the member list; the lists of a tile or of a cell of space (addon/core/lists.py)
// replace a range's members by those that can matter there, when the range has a slot.

uniform isampler2D uLists;          // the member list, then the tiles' and the cells' lists (node blocks)

int LIST(int i) { return texelFetch(uLists, ivec2(i & (DATA_WIDTH - 1), i >> DATA_WIDTH_LOG2), 0).x; }

vec4 tableFetch(sampler2D t, int i) { return texelFetch(t, ivec2(i & (DATA_WIDTH - 1), i >> DATA_WIDTH_LOG2), 0); }

#if LISTS_TILES
// Per tile of uTileSize x uTileSize pixels and listed range: (first, count) of the members whose
// bound meets the tile's frustum (widened for the normals and the pre-pass's cone). Every ray of
// the tile stays in that frustum, so it meets what it would meet with every member.
uniform sampler2D uTileTable;
uniform int uTileSlots;             // listed ranges per tile
uniform int uTileSize;              // pixels per side of a tile
uniform int uTilesX;                // tiles per row
int gTile = 0;                      // this invocation's tile

void tileAt(vec2 pixel) { gTile = (int(pixel.y) / uTileSize) * uTilesX + int(pixel.x) / uTileSize; }

ivec2 rangeT(vec4 r) {
    int slot = int(r.z);
    vec4 t = tableFetch(uTileTable, max(gTile * uTileSlots + slot, 0));
    return (slot >= 0) ? ivec2(t.xy) : ivec2(r.xy);
}
#endif

#if LISTS_CELLS
// A grid of cells over the listed members' bounds, grown by uCellMargin: per cell and listed range
// of a MIN context, the members that can be nearest somewhere in the cell, and a lower bound on the
// field of every other member there (lex), so the field is exact wherever it is below that bound.
// Outside the grid, every member is at least its tightness times (the distance to the grid plus the
// margin) away.
uniform sampler2D uCellTable;       // per cell and listed range: first, count, lex, the context's tightness
uniform int uCellSlots;
uniform vec3 uCellOrigin;           // the grid's lower corner
uniform vec3 uCellSize;             // one cell's size per axis
uniform ivec3 uCellDims;
uniform float uCellMargin;
int gCell = 0;                      // the cell of the point map() evaluates, clamped to the grid
float gCellOutside = -1.0;          // >= 0: the point lies outside the grid, this far plus the margin

void cellsAt(vec3 p) {
    vec3 g = clamp(floor((p - uCellOrigin) / uCellSize), vec3(0.0), vec3(uCellDims - 1));
    ivec3 c = ivec3(g);
    gCell = (c.z * uCellDims.y + c.y) * uCellDims.x + c.x;
    vec3 half_ = 0.5 * vec3(uCellDims) * uCellSize;
    vec3 q = abs(p - (uCellOrigin + half_)) - half_;
    float outside = length(max(q, 0.0));
    gCellOutside = (outside > 0.0) ? outside + uCellMargin : -1.0;
}

// A listed range's entries are pairs (block, bits of L: the member's field is at least L in the cell),
// sorted by L, so a loop can stop at the first L that is not below its running minimum (stride 2);
// an unlisted range is the member list itself (stride 1).
ivec2 rangeC(vec4 r, inout float lex, out int stride) {
    int slot = int(r.w);
    vec4 c = tableFetch(uCellTable, max(gCell * uCellSlots + slot, 0));
    if (slot >= 0) lex = min(lex, (gCellOutside >= 0.0) ? c.w * gCellOutside : c.z);
    stride = (slot >= 0) ? 2 : 1;
    return (slot >= 0) ? ivec2(c.xy) : ivec2(r.xy);
}
#endif

#if LISTS_TILES && LISTS_CELLS
// A primary ray reads its tile's lists (short, shared by the tile's rays) until its invocation has
// run RAY_CELLS_AFTER iterations, then the cells' lists (core/constants.py RAY_CELLS_AFTER):
// both fields are exact where the ray can meet a surface. rangeCB is rangeC with no members, nor
// bound, while the tile's lists serve.
bool gRayCells = false;

ivec2 rangeCB(vec4 r, inout float lex, out int stride) {
    float l = lex;
    ivec2 c = rangeC(r, l, stride);
    lex = gRayCells ? l : lex;
    return ivec2(c.x, gRayCells ? c.y : 0);
}
#endif
