#include "vfix/drivers/fake_gige_camera.hpp"

#include <arv.h>

#include <stdexcept>

namespace vfix::drivers {

struct FakeGigECamera::Impl {
  std::string serial;
  ArvGvFakeCamera* camera = nullptr;
};

FakeGigECamera::FakeGigECamera(const std::string& serial) : impl_(std::make_unique<Impl>()) {
  impl_->serial = serial;
  impl_->camera = arv_gv_fake_camera_new("lo", serial.c_str());
  if (!impl_->camera || !arv_gv_fake_camera_is_running(impl_->camera)) {
    if (impl_->camera) g_object_unref(impl_->camera);
    throw std::runtime_error("fake GigE camera '" + serial + "': cannot serve on the loopback interface 'lo'");
  }
}

FakeGigECamera::~FakeGigECamera() { g_object_unref(impl_->camera); }

std::string FakeGigECamera::id() const { return "Aravis-Fake-" + impl_->serial; }

}  // namespace vfix::drivers
