// Rasterization with legacy OpenGL on an OSMesa context. The projection is built by hand from
// the camera (no GLU), so it matches the sphere tracer's camera: forward f, right r = f × up,
// true up u = r × f, image plane at distance 1 with height 2 tan(fov/2).
#include "oracles/osmesa/osmesa.h"

#include "core/render.h"

#include <GL/osmesa.h>
#include <GL/gl.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace softmarch::osmesa {
namespace {

struct Context {
  OSMesaContext ctx = nullptr;
  std::vector<unsigned char> buffer;
  Context(int w, int h) : buffer(static_cast<std::size_t>(w) * h * 4) {
    ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
    if (!ctx) throw std::runtime_error("OSMesa: OSMesaCreateContextExt failed");
    if (!OSMesaMakeCurrent(ctx, buffer.data(), GL_UNSIGNED_BYTE, w, h)) {
      OSMesaDestroyContext(ctx);
      throw std::runtime_error("OSMesa: OSMesaMakeCurrent failed");
    }
  }
  ~Context() {
    OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0);  // unbind first, or Mesa keeps the framebuffer
    OSMesaDestroyContext(ctx);
  }
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;
};

}  // namespace

std::string version() {
  Context c(4, 4);
  const auto* ver = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  const auto* ren = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  return std::string("OpenGL ") + (ver ? ver : "?") + " / " + (ren ? ren : "?");
}

void load_camera(const Camera& cam, int W, int H, int viewport_w, int viewport_h, double n, double fclip) {
  const CameraFrame fr(cam, W, H);
  const Vec3d &f = fr.f, &r = fr.r, &u = fr.u;
  const double ty = fr.tan_half_fov, tx = ty * fr.aspect;
  // View matrix (column-major for OpenGL): rows r, u, −f; eye at the origin.
  GLdouble view[16] = {r.x(), u.x(), -f.x(), 0, r.y(), u.y(), -f.y(), 0, r.z(), u.z(), -f.z(), 0,
                       -r.dot(cam.eye), -u.dot(cam.eye), f.dot(cam.eye), 1};
  glViewport(0, 0, viewport_w, viewport_h);
  glMatrixMode(GL_PROJECTION);
  glLoadIdentity();
  glFrustum(-tx * n, tx * n, -ty * n, ty * n, n, fclip);
  glMatrixMode(GL_MODELVIEW);
  glLoadMatrixd(view);
}

Raster rasterize(const Mesh& mesh, const Camera& cam, double n, double fclip) {
  const int W = cam.width, H = cam.height;
  Context c(W, H);
  const CameraFrame fr(cam);
  const Vec3d &f = fr.f, &r = fr.r, &u = fr.u;
  const double ty = fr.tan_half_fov, tx = ty * fr.aspect;
  load_camera(cam, W, H, W, H, n, fclip);
  glClearColor(0, 0, 0, 0);
  glClearDepth(1.0);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_CULL_FACE);
  glColor4f(1, 1, 1, 1);
  glBegin(GL_TRIANGLES);
  for (const auto& t : mesh.triangles)
    for (int k : t) glVertex3d(mesh.vertices[k].x(), mesh.vertices[k].y(), mesh.vertices[k].z());
  glEnd();
  glFinish();
  std::vector<float> z(static_cast<std::size_t>(W) * H);
  glReadPixels(0, 0, W, H, GL_DEPTH_COMPONENT, GL_FLOAT, z.data());

  Raster out{Image(W, H, 1), Image(W, H, 1)};
  for (int j = 0; j < H; ++j) {
    const int row = H - 1 - j;  // OpenGL's row 0 is the bottom
    for (int i = 0; i < W; ++i) {
      const std::size_t k = static_cast<std::size_t>(row) * W + i;
      const bool hit = c.buffer[4 * k + 3] != 0;
      out.coverage.at(i, j) = hit ? 1.0f : 0.0f;
      if (!hit) {
        out.depth.at(i, j) = std::numeric_limits<float>::infinity();
        continue;
      }
      // window depth → eye depth z_e (positive distance along f), then → t along the unit ray.
      const double zw = z[k], zn = 2.0 * zw - 1.0;
      const double ze = 2.0 * fclip * n / (fclip + n - zn * (fclip - n));
      const Vec3d d = (f + ((2.0 * (i + 0.5) / W - 1.0) * tx) * r + ((1.0 - 2.0 * (j + 0.5) / H) * ty) * u);
      out.depth.at(i, j) = static_cast<float>(ze * d.norm());
    }
  }
  return out;
}

}  // namespace softmarch::osmesa
