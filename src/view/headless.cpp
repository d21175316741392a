// The headless drawing facade (see anamorph/view/headless.h).
#include "anamorph/view/headless.h"

namespace anamorph {

HeadlessRenderer::HeadlessRenderer() = default;
HeadlessRenderer::~HeadlessRenderer() = default;  // the renderer before its context (member order)

Renderer& HeadlessRenderer::renderer() {
  const std::thread::id here = std::this_thread::get_id();
  if (!context_) {
    context_ = std::make_unique<HeadlessContext>();  // current on this thread
    thread_ = here;
  } else if (thread_ != here) {
    context_->make_current();
    thread_ = here;
  }
  if (!renderer_) renderer_ = std::make_unique<Renderer>();
  return *renderer_;
}

std::function<Image(const Model&, const Camera&, const std::optional<Eigen::Vector2f>&)>
HeadlessRenderer::mask_renderer() {
  return [this](const Model& m, const Camera& c, const std::optional<Eigen::Vector2f>& range) {
    RenderOptions o;
    o.depth_range = range;
    return renderer().render(m, c, o).mask;
  };
}

void HeadlessRenderer::release_current() {
  if (!context_) return;
  context_->release_current();
  thread_ = std::thread::id();  // no thread: the next renderer() makes it current
}

std::unique_ptr<DeformedRenderer> HeadlessRenderer::deformed(const Model& model, FieldPath path) {
  auto dr = std::make_unique<DeformedRenderer>(renderer());
  dr->set_field_path(path);
  dr->set_model(model);
  return dr;
}

}  // namespace anamorph
