// Eyelid margins as rotations about each eye's horizontal axis.
// A point d (head frame, relative to the eye centre, mm) has lid angle
// phi = atan(d.y, d.z) (deg, + up) and lateral offset s = d.x * side (mm, + away from the nose).
// The fissure spans s in [-W_MED, W_LAT]; inside it the opening is lo(s) < phi < up(s).
#define W_MED 10.8
#define W_LAT 11.6
#define U_TOP 20.5
#define L_BOT -21.5
#define C_MID -11.0

uniform vec3 u_eye_centre[2];   // head frame (mm)
uniform vec4 u_lid[2];          // (openness 0..1, upper-lid follow deg, side +-1, unused)
uniform int u_n_eyes;

float lid_phi(vec3 d) { return degrees(atan(d.y, max(d.z, 1e-3))); }

float p34(float x) { float r = sqrt(x); return r * sqrt(r); }   // x^0.75

// upper and lower margins (deg) at lateral offset s for lid state l
// (copied in eyeviewer/render/meshes.py, lid_margins_deg, which picks the
// triangles a frame draws; change both: a render test compares the images)
vec2 lid_margins(float s, vec4 l) {
    float u = s > 0.0 ? s / W_LAT : s / W_MED;          // -1 medial canthus .. +1 lateral
    float w = max(1.0 - u * u, 0.0);
    float canth = mix(-3.0, 2.5, 0.5 + 0.5 * u);
    float uu = u + 0.14 * w;                              // upper peak slightly medial
    float ul = u - 0.10 * w;                              // lowest point slightly lateral
    float follow = l.y * sqrt(w);
    float U = canth + (U_TOP - canth) * sqrt(max(1.0 - uu * uu, 0.0)) + follow;
    float L = canth + (L_BOT - canth) * p34(max(1.0 - ul * ul, 0.0)) + 0.4 * follow;
    float C = canth + (C_MID - canth) * p34(w) + 0.4 * follow;
    float o = clamp(l.x, 0.0, 1.0);
    float up = mix(C, U, o);
    float lo = mix(C + 0.8, L, o);
    if (abs(u) >= 1.0) { up = -90.0; lo = 90.0; }
    return vec2(up, lo);
}

// index of the eye whose socket holds head-frame point p
int lid_eye(vec3 p) { return (u_n_eyes == 2 && p.x > 0.0) ? 1 : 0; }
