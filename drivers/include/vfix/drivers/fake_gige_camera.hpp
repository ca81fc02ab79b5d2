#pragma once
// The protocol peer of the Aravis stereo source: a GigE Vision camera served on loopback.

#include <memory>
#include <string>

namespace vfix::drivers {

/// A GigE Vision fake camera on the loopback interface (Aravis's ArvGvFakeCamera: discovery, GVCP
/// control and GVSP streaming over UDP), for tests and dry runs; device id "Aravis-Fake-<serial>".
/// One per address: a second one on "lo" would share GVCP port 3956 with the first, so a stereo
/// pair on one machine is this camera plus Aravis's in-process fake device "Fake_1".
class FakeGigECamera {
 public:
  explicit FakeGigECamera(const std::string& serial = "VFIX_L");
  ~FakeGigECamera();
  std::string id() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vfix::drivers
