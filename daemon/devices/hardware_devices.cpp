#include "daemon/devices/hardware_devices.hpp"

#include <cstdio>
#include <stdexcept>
#include <utility>

#include "hal/kobuki/kobuki_base.hpp"
#include "hal/odrive/odrive_base.hpp"
#include "hal/realsense/realsense_camera.hpp"
#include "hal/rplidar/rplidar_lidar.hpp"
#include "hal/usb/known_devices.hpp"
#include "hal/usb/usb_monitor.hpp"
#include "hal/usb/usb_reset.hpp"

namespace cmn::daemon {
namespace {

// USB identities (research note §1.1, §2.1, §3.1; hal/usb/known_devices.cpp).
constexpr std::uint16_t kFtdiVid = 0x0403, kFtdiPid = 0x6001;
constexpr std::uint16_t kCp210xVid = 0x10c4, kCp210xPid = 0xea60;
constexpr std::uint16_t kGsUsbVid = 0x1d50, kGsUsbPid = 0x606f;

hal::KobukiParams kobuki_params(const DaemonConfig& cfg, const std::function<void()>& on_start) {
  hal::KobukiParams p;
  p.port = cfg.hal.kobuki.port;
  p.ticks_per_m = cfg.hal.kobuki.ticks_per_m;
  p.wheel_base_m = cfg.hal.kobuki.wheel_base_m;
  p.gyro_heading = cfg.hal.kobuki.gyro_heading;
  p.max_linear_mps = cfg.hal.kobuki.max_linear_mps;
  p.max_angular_radps = cfg.hal.kobuki.max_angular_radps;
  p.twist_timeout_s = cfg.hal.twist_timeout_s;
  p.silence_timeout_s = cfg.hal.kobuki.timeout_s;
  p.on_reader_thread_start = on_start;
  return p;
}

hal::OdriveParams odrive_params(const DaemonConfig& cfg, const std::function<void()>& on_start) {
  const OdriveCanConfig& c = cfg.hal.odrive_can;
  hal::OdriveParams p;
  p.interface = c.interface;
  p.left_node = c.left_node;
  p.right_node = c.right_node;
  p.wheel_radius_m = c.wheel_radius_m;
  p.track_width_m = c.track_width_m;
  p.right_mirrored = c.right_mirrored;
  p.max_linear_mps = c.max_linear_mps;
  p.max_angular_radps = c.max_angular_radps;
  p.twist_timeout_s = cfg.hal.twist_timeout_s;
  p.silence_timeout_s = c.timeout_s;
  p.watchdog_timeout_s = c.watchdog_timeout_s;
  p.firmware = c.firmware == "0.6" ? hal::odrive::Firmware::k06 : hal::odrive::Firmware::k05;
  p.watchdog_configured_over_usb = c.watchdog_set_over_usb;
  p.endpoint_enable_watchdog = c.endpoint_enable_watchdog;
  p.endpoint_watchdog_timeout = c.endpoint_watchdog_timeout;
  p.on_reader_thread_start = on_start;
  return p;
}

hal::RplidarParams rplidar_params(const DaemonConfig& cfg, const std::function<void()>& on_start) {
  const RplidarConfig& c = cfg.hal.rplidar;
  hal::RplidarParams p;
  p.port = c.port;
  p.baud = c.baud;
  p.scan_mode = c.scan_mode == "standard"  ? hal::RplidarScanMode::kStandard
                : c.scan_mode == "express" ? hal::RplidarScanMode::kExpress
                                           : hal::RplidarScanMode::kAuto;
  p.mount_yaw_rad = c.mount_yaw_rad;
  p.mount_x_m = c.mount_x_m;
  p.mount_y_m = c.mount_y_m;
  p.range_min_m = c.range_min_m;
  p.range_max_m = c.range_max_m;
  p.motor_pwm = c.motor_pwm;
  p.silence_timeout_s = c.timeout_s;
  p.on_reader_thread_start = on_start;
  return p;
}

hal::realsense::RealsenseParams realsense_params(const DaemonConfig& cfg, const std::function<void()>& on_start,
                                                 const CameraSeams& seams) {
  const RealsenseConfig& c = cfg.hal.realsense;
  hal::realsense::RealsenseParams p;
  p.serial = c.serial;
  p.width_px = c.width_px;
  p.height_px = c.height_px;
  p.fps = c.fps;
  p.depth_units_m = c.depth_units_m;
  p.intrinsics = {c.fx, c.fy, c.ppx, c.ppy};
  p.mount = {c.mount_x_m, c.mount_y_m, c.mount_z_m, c.mount_roll_rad, c.mount_pitch_rad, c.mount_yaw_rad};
  p.decimation = c.decimation;
  p.min_depth_m = static_cast<float>(c.min_depth_m);
  p.max_depth_m = static_cast<float>(c.max_depth_m);
  p.silence_timeout_s = c.timeout_s;
  // Not a serial / CAN reader: the camera's thread projects whole frames into clouds, so it stays
  // SCHED_OTHER (beside the worker) instead of taking the readers' FIFO row from the control loop's
  // CPU time.
  (void)on_start;
  p.sysfs_root = seams.sysfs_root;
  p.dev_dir = seams.dev_dir;
  if (seams.v4l2) p.ops = *seams.v4l2;
  // A D4xx that stops streaming is reset over USB once before it is declared failed.
  if (seams.usb_reset) {
    p.usb_reset = seams.usb_reset;
    return p;
  }
  const std::string serial = c.serial;
  p.usb_reset = [serial](std::string& why) {
    for (const hal::realsense::UsbId id : hal::realsense::default_realsense_ids()) {
      hal::usb::ResetTarget t;
      t.vendor_id = id.vid;
      t.product_id = id.pid;
      t.selector = serial;
      std::string attempt;
      if (hal::usb::reset_usb_device(t, attempt)) return true;
      if (attempt.find("not attached") == std::string::npos) {
        why = attempt;
        return false;
      }
    }
    why = "no RealSense is attached to reset";
    return false;
  };
  return p;
}

class HardwareDevices final : public RobotDevices {
 public:
  HardwareDevices(const DaemonConfig& cfg, std::function<void()> on_start, const CameraSeams& camera)
      : usb_hotplug_(cfg.hal.usb_hotplug) {
    if (cfg.hal.base == "kobuki") {
      kobuki_ = std::make_unique<hal::KobukiBase>(kobuki_params(cfg, on_start));
    } else {
      odrive_ = std::make_unique<hal::OdriveBase>(odrive_params(cfg, on_start));
    }
    rplidar_ = std::make_unique<hal::RplidarLidar>(rplidar_params(cfg, on_start));
    if (cfg.hal.realsense.enabled)
      depth_ = std::make_unique<hal::realsense::RealsenseDepth>(realsense_params(cfg, on_start, camera));
    if (cfg.hal.realsense.color)
      color_ = std::make_unique<hal::realsense::RealsenseColor>(realsense_params(cfg, on_start, camera));
  }

  ~HardwareDevices() override { stop_and_close(); }

  hal::Base& base() override { return kobuki_ ? static_cast<hal::Base&>(*kobuki_) : *odrive_; }
  hal::Lidar& lidar() override { return *rplidar_; }
  hal::DepthCamera* depth() override { return depth_.get(); }
  hal::ColorCamera* color() override { return color_.get(); }

  void open_and_start() override {
    // Base first: the robot is held still before anything else streams.
    base().open();
    rplidar_->open();
    if (depth_) depth_->open();
    if (color_) color_->open();
    base().start();
    rplidar_->start();
    if (depth_) depth_->start();
    if (color_) color_->start();
    if (usb_hotplug_) watch_usb();
  }

  void stop_and_close() noexcept override {
    monitor_.stop();
    if (kobuki_) kobuki_->stop();
    if (odrive_) odrive_->stop();
    rplidar_->stop();
    if (depth_) depth_->stop();
    if (color_) color_->stop();
    if (kobuki_) kobuki_->close();
    if (odrive_) odrive_->close();
    rplidar_->close();
    if (depth_) depth_->close();
    if (color_) color_->close();
  }

  std::map<std::string, std::string> states() const override {
    std::map<std::string, std::string> s;
    if (kobuki_) {
      const hal::KobukiInfo i = kobuki_->info();
      std::string about;
      if (i.have_firmware) about += "firmware " + i.firmware_string();
      if (i.have_hardware) about += ", hardware " + i.hardware_string();
      if (i.have_udid) about += ", UDID " + i.udid_string();
      if (i.have_core) about += ", battery " + volts(i.battery_v) + (i.charging ? " (charging)" : "");
      s[kobuki_->name()] = with(state_text(*kobuki_), about);
    }
    if (odrive_) {
      const hal::OdriveStatus st = odrive_->status();
      s[odrive_->name()] = with(state_text(*odrive_), "left " + axis_text(st.left) + ", right " + axis_text(st.right) +
                                                          ", bus busy " + std::to_string(st.bus.bus_busy));
    }
    const hal::RplidarStatus r = rplidar_->status();
    s[rplidar_->name()] = with(state_text(*rplidar_), r.model_name + " firmware " + r.firmware + ", " + r.scan_mode +
                                                          ", " + hz(r.scan_rate_hz) + ", " +
                                                          std::to_string(r.beams_per_revolution) + " beams, health " +
                                                          r.health);
    if (depth_) {
      const hal::realsense::RealsenseStatus d = depth_->status();
      s[depth_->name()] = with(state_text(*depth_), d.format + " on " + d.node + ", " + hz(d.fps_measured) + ", resets " +
                                         std::to_string(d.resets));
    }
    if (color_) {
      const hal::realsense::RealsenseStatus d = color_->status();
      s[color_->name()] = with(state_text(*color_), d.format + " on " + d.node + ", " + hz(d.fps_measured) + ", resets " +
                                         std::to_string(d.resets));
    }
    return s;
  }

  bool watchdog_ok() const override {
    for (const hal::Device* d : all()) {
      const hal::DeviceState s = d->state();
      if (s == hal::DeviceState::kClosed || s == hal::DeviceState::kOpen) return false;  // not started
    }
    return true;
  }

  void clear_faults() override {
    if (odrive_) odrive_->clear_errors();
    // A lidar's health error is the device's own: it latches until the device is reconnected,
    // which its driver does when it comes back healthy.
  }

  nlohmann::json metrics() const override {
    nlohmann::json j;
    const hal::Base& b = kobuki_ ? static_cast<const hal::Base&>(*kobuki_) : *odrive_;
    j["deadman_trips"] = b.deadman_trips();
    j["twist_timeout_s"] = b.twist_timeout_s();
    if (kobuki_) {
      const hal::KobukiInfo i = kobuki_->info();
      j["kobuki"] = {{"packets", i.counters.packets},
                     {"bad_checksums", i.counters.bad_checksums},
                     {"resyncs", i.counters.resyncs},
                     {"base_controls_sent", i.base_controls_sent},
                     {"write_errors", i.write_errors},
                     {"connects", i.connects},
                     {"losses", i.losses}};
    }
    if (odrive_) {
      const hal::OdriveStatus st = odrive_->status();
      j["odrive"] = {{"frames_in", st.bus.frames_in},
                     {"frames_out", st.bus.frames_out},
                     {"busy_writes", st.bus.bus_busy},
                     {"bad_frames", st.bus.bad_frames},
                     {"connects", st.connects},
                     {"losses", st.losses}};
    }
    const hal::RplidarStatus r = rplidar_->status();
    j["rplidar"] = {{"revolutions", r.revolution.revolutions},
                    {"bad_checksums", r.parser.bad_checksums},
                    {"bad_check_bits", r.parser.bad_check_bits},
                    {"resyncs", r.parser.resyncs},
                    {"scan_rate_hz", r.scan_rate_hz},
                    {"beams", r.beams_per_revolution},
                    {"connects", r.connects},
                    {"losses", r.losses}};
    if (depth_) {
      const hal::realsense::RealsenseStatus d = depth_->status();
      j["realsense"] = {{"frames", d.frames}, {"resets", d.resets}, {"reconnects", d.reconnects},
                        {"fps", d.fps_measured}};
    }
    if (color_) {
      const hal::realsense::RealsenseStatus d = color_->status();
      j["realsense_color"] = {{"frames", d.frames}, {"resets", d.resets}, {"reconnects", d.reconnects},
                              {"fps", d.fps_measured}};
    }
    j["usb_hotplug"] = monitor_.running() ? "watching" : hotplug_note_;
    return j;
  }

 protected:
  std::vector<const hal::Device*> all() const override {
    std::vector<const hal::Device*> v;
    if (kobuki_) v.push_back(kobuki_.get());
    if (odrive_) v.push_back(odrive_.get());
    v.push_back(rplidar_.get());
    return v;  // not the depth camera: without it the robot goes on with the LiDAR (the worker says so)
  }

 private:
  static std::string with(const std::string& state, const std::string& about) {
    return about.empty() ? state : state + "; " + about;
  }
  static std::string volts(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1f V", v);
    return b;
  }
  static std::string hz(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1f Hz", v);
    return b;
  }
  static std::string axis_text(const hal::OdriveAxisStatus& a) {
    const std::string state = a.state.empty() ? "no heartbeat" : a.state;
    return state + (a.error.empty() || a.error == "NONE" ? "" : " (" + a.error + ")");
  }

  // An unplugged USB device stops the robot at once: its driver drops the link (kStale) instead
  // of waiting out its silence time-out, and reconnects with back-off when the device is back.
  void watch_usb() {
    const auto left = [](hal::DeviceLink& link, const char* what) {
      return [&link, what](const hal::usb::UsbEvent& e) {
        if (e.kind != hal::usb::UsbEvent::Kind::kLeft) return;
        link.request_reconnect(std::string(what) + " left the USB bus (" + e.bus_path + ")");
      };
    };
    if (kobuki_) monitor_.subscribe({kFtdiVid, kFtdiPid, "kobuki", ""}, left(kobuki_->link(), "the Kobuki"));
    if (odrive_) monitor_.subscribe({kGsUsbVid, kGsUsbPid, "", ""}, left(odrive_->link(), "the CAN adapter"));
    monitor_.subscribe({kCp210xVid, kCp210xPid, "", ""}, left(rplidar_->link(), "the RPLIDAR"));
    // One camera, two streams: both drop their node when it leaves the bus.
    hal::realsense::RealsenseDepth* depth = depth_.get();
    hal::realsense::RealsenseColor* color = color_.get();
    if (depth || color) {
      for (const hal::realsense::UsbId id : hal::realsense::default_realsense_ids()) {
        monitor_.subscribe({id.vid, id.pid, "", ""}, [depth, color](const hal::usb::UsbEvent& e) {
          if (e.kind != hal::usb::UsbEvent::Kind::kLeft) return;
          if (depth) depth->request_reconnect("the RealSense left the USB bus");
          if (color) color->request_reconnect("the RealSense left the USB bus");
        });
      }
    }
    std::string why;
    if (!monitor_.start(why)) {
      hotplug_note_ = "off: " + why;
      std::fprintf(stderr, "cmnd: USB hot-plug is not watched (%s); an unplugged device stops the robot after "
                           "its time-out instead\n", why.c_str());
    }
  }

  bool usb_hotplug_;
  std::unique_ptr<hal::KobukiBase> kobuki_;
  std::unique_ptr<hal::OdriveBase> odrive_;
  std::unique_ptr<hal::RplidarLidar> rplidar_;
  std::unique_ptr<hal::realsense::RealsenseDepth> depth_;
  std::unique_ptr<hal::realsense::RealsenseColor> color_;  // hal.realsense.color
  hal::usb::UsbMonitor monitor_;
  std::string hotplug_note_ = "off (hal.usb_hotplug false)";
};

}  // namespace

std::unique_ptr<RobotDevices> make_hardware_devices(const DaemonConfig& cfg, std::function<void()> on_reader_thread_start,
                                                    const CameraSeams& camera) {
  return std::make_unique<HardwareDevices>(cfg, std::move(on_reader_thread_start), camera);
}

}  // namespace cmn::daemon
