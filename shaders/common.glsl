// Shared constants and helpers (mirrors eyeviewer/render/meshes.py).  Units: mm, degrees.
#define PI 3.14159265
#define R_EYE 12.0
#define R_CORNEA 7.8
#define R_LIMBUS 5.8
#define Z_LIMBUS 10.5052368
#define Z_CORNEA 5.2898749
#define Z_IRIS 9.85
#define R_IRIS 5.95
#define N_CORNEA 1.376

uniform vec3 u_cam;          // camera position, head frame (mm)
uniform vec3 u_key_dir;      // unit vector toward the key light
uniform vec3 u_fill_dir;     // unit vector toward the fill light
uniform int u_ids;           // 1: flat id colours for tests (pupil blue, iris red, sclera green, skin black)

// display encoding: a gentle shoulder, then gamma 2 (sqrt: cheap on software GL)
vec3 to_srgb(vec3 c) { return sqrt(clamp(c / (1.0 + 0.12 * c), 0.0, 1.0)); }
vec3 from_srgb(vec3 c) { return c * c; }
