#include "conformance/conformance.h"
#include "oracles/bullet/bullet.h"
#include "oracles/cgal/cgal.h"
#include "oracles/embree/embree.h"
#include "oracles/osmesa/osmesa.h"
#include "optimized/cpu/backend.h"
#include "optimized/cpu/delaunay.h"
#include "optimized/cpu/raymarch.h"
#include "optimized/cpu/xpbd.h"
#include "reference/delaunay/delaunay.h"
#include "reference/raymarch/raymarch.h"
#include "reference/sdf/backend.h"
#include "reference/xpbd/xpbd.h"
#if SOFTMARCH_HAVE_CUDA
#include "optimized/cuda/backend.h"
#endif

namespace softmarch::conform {

void register_all_backends() {
  Registry& r = Registry::instance();
  ref::register_sdf_backend(r);
  opt::register_sdf_backend(r);
#if SOFTMARCH_HAVE_CUDA
  cuda::register_sdf_backend(r);
#endif
  cgal::register_sdf_backend(r);
  ref::register_delaunay_backend(r);
  opt::register_delaunay_backend(r);
  cgal::register_delaunay_backend(r);
  ref::register_simulate_backend(r);
  opt::register_simulate_backend(r);
  bullet::register_simulate_backend(r);
  ref::register_render_backend(r);
  opt::register_render_backend(r);
  embree::register_render_backends(r);
  osmesa::register_render_backend(r);
}

}  // namespace softmarch::conform
