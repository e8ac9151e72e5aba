// The `osmesa` render backend: the triangle-mesh version of the scene (core/tessellate.h:
// primitives by their parametric tessellations, spheres included, a plane as a large square, any
// other object by OpenVDB's level-set mesh of its reference SDF, oracles/openvdb/level_set.h)
// rasterized by Mesa's llvmpipe through OSMesa, with the same camera and the same shading
// equation (core/render.h shade()) in a GLSL fragment shader, per pixel, with interpolated
// corner normals; the normal image is a second pass into a float framebuffer. Depth is the fragment's distance t to the eye, written linearly into the
// 24-bit depth buffer as t / far (far: 1.5 × the farthest corner of the world's box, a quantum
// of far / 2^24) and read back; the near plane is half the distance to the box (1e-6 × far
// when the eye is inside it).
// These images are the golden images (fixtures/golden/); docs/raymarch.md lists what they depend on.
#define GL_GLEXT_PROTOTYPES 1
#include <GL/osmesa.h>
#include <GL/gl.h>
#include <GL/glext.h>

#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <tuple>
#include <stdexcept>

#include "core/tessellate.h"
#include "oracles/openvdb/level_set.h"
#include "oracles/osmesa/osmesa.h"

namespace softmarch::osmesa {
namespace {

constexpr int kMaxLights = 8;

const char* kVertexShader = R"(#version 120
varying vec3 v_pos;
varying vec3 v_normal;
varying vec3 v_albedo;
void main() {
  v_pos = gl_Vertex.xyz;        // world space: the modelview matrix holds the camera only
  v_normal = gl_Normal;
  v_albedo = gl_Color.rgb;
  gl_Position = gl_ModelViewProjectionMatrix * gl_Vertex;
}
)";

// shade() of core/render.h, term by term.
const char* kFragmentShader = R"(#version 120
varying vec3 v_pos;
varying vec3 v_normal;
varying vec3 v_albedo;
uniform vec3 u_eye;
uniform float u_ambient;
uniform float u_specular;
uniform float u_shininess;
uniform float u_far_t;
uniform int u_lights;
uniform int u_type[8];        // 0 directional, 1 point
uniform vec3 u_vec[8];        // directional: unit direction towards the light; point: position
uniform vec3 u_radiance[8];   // intensity * colour
void main() {
  vec3 n = normalize(v_normal);
  vec3 view = normalize(v_pos - u_eye);
  if (dot(n, view) > 0.0) n = -n;  // seen from inside
  vec3 diffuse = vec3(u_ambient);
  vec3 spec = vec3(0.0);
  for (int i = 0; i < 8; ++i) {
    if (i >= u_lights) break;
    vec3 L = u_type[i] == 0 ? u_vec[i] : normalize(u_vec[i] - v_pos);
    float ndl = dot(n, L);
    if (ndl <= 0.0) continue;
    diffuse += ndl * u_radiance[i];
    vec3 h = normalize(L - view);
    spec += pow(max(0.0, dot(n, h)), u_shininess) * u_radiance[i];
  }
  gl_FragColor = vec4(v_albedo * diffuse + u_specular * spec, 1.0);
  gl_FragDepth = length(v_pos - u_eye) / u_far_t;
}
)";

// The normal image: the same surface (the same depth write), its unit normal facing the eye as
// the colour, into a 32-bit float colour buffer (a framebuffer object), so that it is not rounded
// to 8 bits.
const char* kNormalShader = R"(#version 120
varying vec3 v_pos;
varying vec3 v_normal;
uniform vec3 u_eye;
uniform float u_far_t;
void main() {
  vec3 n = normalize(v_normal);
  if (dot(n, v_pos - u_eye) > 0.0) n = -n;  // seen from inside
  gl_FragColor = vec4(n, 1.0);
  gl_FragDepth = length(v_pos - u_eye) / u_far_t;
}
)";

GLuint compile(GLenum type, const char* src) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("OSMesa: shader compilation failed: ") + log);
  }
  return s;
}

class OsmesaRenderer final : public Renderer {
 public:
  OsmesaRenderer(const Scene& scene, const std::vector<SceneObjectMesh>& objects) : scene_(scene) {
    for (const SceneObjectMesh& o : objects)
      for (const Vec3d& p : o.mesh.vertices) box_.extend(p);
    // Indexed vertices: corners that share a mesh vertex and the same corner normal (everywhere
    // but at creases) become one vertex, so each is shaded once.
    for (const SceneObjectMesh& o : objects) {
      std::map<std::tuple<int, float, float, float>, unsigned> index;
      for (std::size_t t = 0; t < o.mesh.triangles.size(); ++t)
        for (int k = 0; k < 3; ++k) {
          const int vi = o.mesh.triangles[t][static_cast<std::size_t>(k)];
          const Vec3f n = o.normals[3 * t + static_cast<std::size_t>(k)].cast<float>();
          const auto key = std::make_tuple(vi, n.x(), n.y(), n.z());
          auto it = index.find(key);
          if (it == index.end()) {
            it = index.emplace(key, static_cast<unsigned>(vertices_.size() / kStride)).first;
            const Vec3d& p = o.mesh.vertices[static_cast<std::size_t>(vi)];
            for (int c = 0; c < 3; ++c) vertices_.push_back(static_cast<float>(p[c]));
            for (int c = 0; c < 3; ++c) vertices_.push_back(n[c]);
            for (int c = 0; c < 3; ++c) vertices_.push_back(static_cast<float>(o.color[c]));
          }
          indices_.push_back(it->second);
        }
    }
  }
  ~OsmesaRenderer() override { release(); }
  OsmesaRenderer(const OsmesaRenderer&) = delete;
  OsmesaRenderer& operator=(const OsmesaRenderer&) = delete;

  RenderResult render(const Camera& camera, const RenderOptions& opts) const override {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto start = std::chrono::steady_clock::now();
    const int W = render_width(camera, opts), H = render_height(camera, opts);
    const int s = scene_.render.supersample;
    RenderResult out;
    Image big, depth;
    draw(camera, W, H, W * s, H * s, &big, s == 1 ? &out.depth : nullptr, &out.stats);
    out.color = downsample(big, s);
    if (s > 1) {
      Image unused;
      RenderStats st;
      draw(camera, W, H, W, H, &unused, &out.depth, &st);
      out.stats.rays += st.rays;
    }
    if (!opts.depth_only) out.normal = draw_normals(camera, W, H);  // the context is W × H now
    out.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return out;
  }

 private:
  void release() const {
    if (ctx_) {
      OSMesaMakeCurrent(ctx_, buffer_.data(), GL_UNSIGNED_BYTE, width_, height_);
      if (vbo_) glDeleteBuffers(1, &vbo_);
      if (ibo_) glDeleteBuffers(1, &ibo_);
      if (program_) glDeleteProgram(program_);
      if (normal_program_) glDeleteProgram(normal_program_);
      if (fbo_) glDeleteFramebuffers(1, &fbo_);
      if (rbo_[0]) glDeleteRenderbuffers(2, rbo_);
      OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0);
      OSMesaDestroyContext(ctx_);
    }
    ctx_ = nullptr;
    vbo_ = 0;
    ibo_ = 0;
    program_ = 0;
    normal_program_ = 0;
    fbo_ = 0;
    rbo_[0] = rbo_[1] = 0;
  }

  static GLuint link(const char* vertex, const char* fragment) {
    const GLuint vs = compile(GL_VERTEX_SHADER, vertex), fs = compile(GL_FRAGMENT_SHADER, fragment);
    const GLuint p = glCreateProgram();
    glAttachShader(p, vs);
    glAttachShader(p, fs);
    glLinkProgram(p);
    glDeleteShader(vs);
    glDeleteShader(fs);
    GLint ok = 0;
    glGetProgramiv(p, GL_LINK_STATUS, &ok);
    if (!ok) throw std::runtime_error("OSMesa: shader link failed");
    return p;
  }

  // Near and far planes from the world's box as seen from the eye.
  void clip_planes(const Camera& cam, double* near, double* far) const {
    *far = 1.0;
    *near = 1e-3;
    if (box_.empty()) return;
    double dmax = 0;
    for (int c = 0; c < 8; ++c) {
      const Vec3d q((c & 1) ? box_.hi.x() : box_.lo.x(), (c & 2) ? box_.hi.y() : box_.lo.y(), (c & 4) ? box_.hi.z() : box_.lo.z());
      dmax = std::max(dmax, (q - cam.eye).norm());
    }
    const Vec3d nearest = cam.eye.cwiseMax(box_.lo).cwiseMin(box_.hi);
    *far = 1.5 * dmax;
    *near = std::max(0.5 * (nearest - cam.eye).norm(), 1e-6 * *far);
  }

  void draw_mesh() const {
    glBindBuffer(GL_ARRAY_BUFFER, vbo_);
    glEnableClientState(GL_VERTEX_ARRAY);
    glEnableClientState(GL_NORMAL_ARRAY);
    glEnableClientState(GL_COLOR_ARRAY);
    glVertexPointer(3, GL_FLOAT, kStride * sizeof(float), nullptr);
    glNormalPointer(GL_FLOAT, kStride * sizeof(float), reinterpret_cast<const void*>(3 * sizeof(float)));
    glColorPointer(3, GL_FLOAT, kStride * sizeof(float), reinterpret_cast<const void*>(6 * sizeof(float)));
    // One draw call for the whole world (the albedo is a vertex attribute).
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ibo_);
    glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(indices_.size()), GL_UNSIGNED_INT, nullptr);
    glFinish();
  }

  // The unit normal at each pixel centre (zero where nothing is hit), W × H, the current context's size.
  Image draw_normals(const Camera& cam, int W, int H) const {
    if (!fbo_) {
      glGenFramebuffers(1, &fbo_);
      glGenRenderbuffers(2, rbo_);
      glBindRenderbuffer(GL_RENDERBUFFER, rbo_[0]);
      glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA32F, W, H);
      glBindRenderbuffer(GL_RENDERBUFFER, rbo_[1]);
      glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, W, H);
      glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, rbo_[0]);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, rbo_[1]);
      if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
        throw std::runtime_error("OSMesa: the float normal framebuffer is incomplete");
      normal_program_ = link(kVertexShader, kNormalShader);
    }
    glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
    double near = 0, far = 0;
    clip_planes(cam, &near, &far);
    load_camera(cam, W, H, W, H, near, far);
    glClearColor(0, 0, 0, 0);
    glClearDepth(1.0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glUseProgram(normal_program_);
    glUniform3f(glGetUniformLocation(normal_program_, "u_eye"), float(cam.eye.x()), float(cam.eye.y()), float(cam.eye.z()));
    glUniform1f(glGetUniformLocation(normal_program_, "u_far_t"), float(far));
    draw_mesh();
    std::vector<float> px(static_cast<std::size_t>(W) * H * 4);
    glReadPixels(0, 0, W, H, GL_RGBA, GL_FLOAT, px.data());
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    Image n(W, H, 3, 0.0f);
    for (int j = 0; j < H; ++j)
      for (int i = 0; i < W; ++i) {
        const std::size_t k = 4 * (static_cast<std::size_t>(H - 1 - j) * W + i);  // row 0 is the bottom
        if (px[k + 3] == 0) continue;
        Vec3d v(px[k], px[k + 1], px[k + 2]);
        v.normalize();  // the float buffer keeps the shader's unit vector; normalized again in double
        for (int c = 0; c < 3; ++c) n.at(i, j, c) = static_cast<float>(v[c]);
      }
    return n;
  }

  // The context, the program and the vertex buffer, made once per image size.
  void ensure(int w, int h) const {
    if (ctx_ && w == width_ && h == height_) {
      if (!OSMesaMakeCurrent(ctx_, buffer_.data(), GL_UNSIGNED_BYTE, w, h)) throw std::runtime_error("OSMesa: MakeCurrent failed");
      return;
    }
    release();
    width_ = w;
    height_ = h;
    buffer_.assign(static_cast<std::size_t>(w) * h * 4, 0);
    ctx_ = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
    if (!ctx_) throw std::runtime_error("OSMesa: OSMesaCreateContextExt failed");
    if (!OSMesaMakeCurrent(ctx_, buffer_.data(), GL_UNSIGNED_BYTE, w, h)) throw std::runtime_error("OSMesa: MakeCurrent failed");
    program_ = link(kVertexShader, kFragmentShader);
    glGenBuffers(1, &vbo_);
    glBindBuffer(GL_ARRAY_BUFFER, vbo_);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vertices_.size() * sizeof(float)), vertices_.data(), GL_STATIC_DRAW);
    glGenBuffers(1, &ibo_);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ibo_);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(indices_.size() * sizeof(unsigned)), indices_.data(),
                 GL_STATIC_DRAW);
  }

  void draw(const Camera& cam, int W, int H, int Wb, int Hb, Image* color, Image* depth, RenderStats* st) const {
    ensure(Wb, Hb);
    double far = 1.0, near = 1e-3;
    clip_planes(cam, &near, &far);
    load_camera(cam, W, H, Wb, Hb, near, far);
    const Vec3d bg = scene_.render.background;
    glClearColor(static_cast<GLfloat>(bg.x()), static_cast<GLfloat>(bg.y()), static_cast<GLfloat>(bg.z()), 0);
    glClearDepth(1.0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_CULL_FACE);
    glDisable(GL_DITHER);
    glUseProgram(program_);
    const RenderSettings& rs = scene_.render;
    glUniform3f(glGetUniformLocation(program_, "u_eye"), float(cam.eye.x()), float(cam.eye.y()), float(cam.eye.z()));
    glUniform1f(glGetUniformLocation(program_, "u_ambient"), float(rs.ambient));
    glUniform1f(glGetUniformLocation(program_, "u_specular"), float(rs.specular));
    glUniform1f(glGetUniformLocation(program_, "u_shininess"), float(rs.shininess));
    glUniform1f(glGetUniformLocation(program_, "u_far_t"), float(far));
    glUniform1i(glGetUniformLocation(program_, "u_lights"), static_cast<GLint>(scene_.lights.size()));
    for (std::size_t i = 0; i < scene_.lights.size(); ++i) {
      const Light& l = scene_.lights[i];
      const std::string k = "[" + std::to_string(i) + "]";
      const bool dir = l.type == Light::Type::Directional;
      const Vec3d v = dir ? Vec3d(-l.direction.normalized()) : l.position;
      const Vec3d rad = l.intensity * l.color;
      glUniform1i(glGetUniformLocation(program_, ("u_type" + k).c_str()), dir ? 0 : 1);
      glUniform3f(glGetUniformLocation(program_, ("u_vec" + k).c_str()), float(v.x()), float(v.y()), float(v.z()));
      glUniform3f(glGetUniformLocation(program_, ("u_radiance" + k).c_str()), float(rad.x()), float(rad.y()), float(rad.z()));
    }
    draw_mesh();
    std::vector<float> z(static_cast<std::size_t>(Wb) * Hb);
    if (depth) glReadPixels(0, 0, Wb, Hb, GL_DEPTH_COMPONENT, GL_FLOAT, z.data());
    *color = Image(Wb, Hb, 3);
    if (depth) *depth = Image(Wb, Hb, 1);
    for (int j = 0; j < Hb; ++j) {
      const int row = Hb - 1 - j;  // OpenGL's row 0 is the bottom
      for (int i = 0; i < Wb; ++i) {
        const std::size_t k = static_cast<std::size_t>(row) * Wb + i;
        const bool hit = buffer_[4 * k + 3] != 0;
        ++st->rays;
        ++(hit ? st->hits : st->misses);
        for (int c = 0; c < 3; ++c) color->at(i, j, c) = buffer_[4 * k + c] / 255.0f;
        if (depth) depth->at(i, j) = hit ? static_cast<float>(static_cast<double>(z[k]) * far) : std::numeric_limits<float>::infinity();
      }
    }
  }

  Scene scene_;
  static constexpr int kStride = 9;
  std::vector<float> vertices_;  // per vertex: position, normal, albedo
  std::vector<unsigned> indices_;  // three per triangle
  Aabb box_;
  mutable std::mutex mutex_;
  mutable OSMesaContext ctx_ = nullptr;
  mutable std::vector<unsigned char> buffer_;
  mutable int width_ = 0, height_ = 0;
  mutable GLuint vbo_ = 0, ibo_ = 0, program_ = 0, normal_program_ = 0, fbo_ = 0, rbo_[2] = {0, 0};
};

class OsmesaRenderBackend final : public RenderBackend {
 public:
  explicit OsmesaRenderBackend(double rel) : rel_(rel) {}
  std::string name() const override { return "osmesa"; }
  BackendRole role() const override { return BackendRole::Oracle; }
  std::string description() const override {
    return "Mesa OSMesa (llvmpipe) raster of the tessellated world, GLSL shade(), float normal pass, no shadows or AO";
  }
  std::unique_ptr<Renderer> prepare(const Scene& scene, std::string* why) const override {
    return make_raster_renderer(scene, rel_, why);
  }

 private:
  double rel_;
};

}  // namespace

std::unique_ptr<Renderer> make_raster_renderer(const Scene& scene, double relative_error, std::string* why) {
  for (const Light& l : scene.lights)
    if (l.shadow != Light::Shadow::None) {
      *why = "shadows are not rasterized (no shadow maps): the raster goldens are unshadowed";
      return nullptr;
    }
  if (scene.render.ambient_occlusion) {
    *why = "ambient occlusion is a sphere-tracing estimate: not rasterized";
    return nullptr;
  }
  if (scene.lights.size() > kMaxLights) {
    *why = "more than 8 lights";
    return nullptr;
  }
  std::vector<SceneObjectMesh> objects;
  if (scene.sdf) {
    auto o = tessellate_world(*scene.sdf, relative_error, true, scene.camera.eye, scene.render.max_distance, why,
                              vdb::level_set_mesher());
    if (!o) return nullptr;
    objects = std::move(*o);
  }
  return std::make_unique<OsmesaRenderer>(scene, objects);
}

void register_render_backend(Registry& r) { r.add(std::make_unique<OsmesaRenderBackend>(kRelativeError)); }

}  // namespace softmarch::osmesa
