// RTSan bracket for tests: code between construction and destruction of RtSection is treated as
// real-time by the RTSan runtime linked into the test binary; an allocation, a mutex lock or
// another blocking call inside it aborts the process with "Real-time violation".
#pragma once

extern "C" {
void __rtsan_init();
void __rtsan_realtime_enter();
void __rtsan_realtime_exit();
}

namespace robocut::test {

class RtSection {
 public:
  RtSection() {
    static const bool kInit = [] {
      __rtsan_init();
      return true;
    }();
    (void)kInit;
    __rtsan_realtime_enter();
  }
  ~RtSection() { __rtsan_realtime_exit(); }
  RtSection(const RtSection&) = delete;
  RtSection& operator=(const RtSection&) = delete;
};

}  // namespace robocut::test
