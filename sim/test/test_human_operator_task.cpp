// The human operator model doing the whole task in a small world of its own, without MuJoCo: a
// slave that follows the handle a delay late, a bolt it can grasp, a block with a blind hole whose
// rim and floor stop the held bolt, and the stop's force fed back a delay late. Its eyes have no
// errors here, so what is tested is how it acts on what it sees and feels, under delay too.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <deque>

#include "vfix/sim/haptic_master.hpp"
#include "vfix/sim/human_operator.hpp"

namespace vfix::sim {
namespace {

using Eigen::Vector3d;

// The camera looks straight down (REP 105: x right, y down, z forward): image right is base -y,
// image down is base -x.
Eigen::Matrix3d camera_looking_down() {
  Eigen::Matrix3d R;
  R.col(0) = Vector3d(0, -1, 0);
  R.col(1) = Vector3d(-1, 0, 0);
  R.col(2) = Vector3d(0, 0, -1);
  return R;
}

struct ToyTask {
  // Base frame, table at z = 0.
  Vector3d bolt_base{0.52, 0.03, 0.0};  ///< Where the bolt stands.
  double bolt_height_m = 0.05, shank_radius_m = 0.004;
  Vector3d rim_centre_base{0.50, -0.06, 0.03};  ///< The block's top, at the hole's axis.
  double hole_radius_m = 0.0075, hole_depth_m = 0.02, block_half_m = 0.025;
  Vector3d seen_hole_offset_m = Vector3d::Zero();  ///< What the eyes get wrong about the hole.
  double seen_hole_farther_m = 0;                  ///< ...and how much farther along the line of sight they put it.
  double camera_tilt_rad = 0;                      ///< The camera's axis turned from straight down towards +x.
  /// As the eye-in-hand camera does: the hole is not shown while it lies under the tool.
  bool hole_hidden_under_tool = false;
  bool table_marks = false;        ///< The image shows spots of the table's grain around the tool.
  double told_block_height_m = 0;  ///< What the operator is told of the block's height (0: nothing).
  double delay_s = 0;              ///< Each way: commands, feedback and video.
  double feedback_scale = 0.5, feedback_max_N = 4.0, feedback_damping_Ns_m = 30.0;

  struct Outcome {
    bool released = false, in_hole = false;
    double end_off_axis_m = -1, end_below_rim_m = 0;
    int place_attempts = 0;
    bool gave_up = false;
    HumanOperator::LoweringsJudged judged;
  };

  Outcome run(double max_s = 40) const {
    const double scale = 4.5;
    const Eigen::Matrix3d R_base_camera =
        Eigen::AngleAxisd(-camera_tilt_rad, Vector3d::UnitY()).toRotationMatrix() * camera_looking_down();
    const Vector3d p_camera_tool(0, 0.04, 0.12);  // the tool 12 cm in front of the lens, a little low in the image
    teleop::MappingConfig mc;
    mc.position_scale = scale;
    const Vector3d tool_start(0.45, 0.0, 0.15);
    teleop::MasterSlaveMapping mapping(mc, Vector3d::Zero(), tool_start, R_base_camera);
    HumanOperatorConfig hc;
    hc.eyes.lateral_sd_rad = hc.eyes.depth_bias_sd_m = hc.eyes.depth_noise_sd_m = hc.eyes.size_error_sd = 0;
    hc.endpoint_spread = 0;
    hc.video_delay_s = delay_s;
    hc.hole_depth_m = hole_depth_m;
    hc.fixture_height_m = told_block_height_m;
    HumanOperator op(mapping, scale, R_base_camera, p_camera_tool, hc);
    SimHapticMaster master(SimMasterConfig{});

    const int d = static_cast<int>(std::lround(delay_s / 0.001));
    std::deque<Vector3d> commands(d + 1, tool_start), feedback(d + 1, Vector3d::Zero());
    std::deque<double> gripper(d + 1, 0.0);
    const Vector3d up = Vector3d::UnitZ();
    bool held = false;
    double end_below_tool = 0;
    Vector3d bolt_end = bolt_base, tool = tool_start;
    Outcome out;
    for (int k = 0; k < static_cast<int>(max_s / 0.001) && !op.done(); ++k) {
      const double t = 0.001 * k;
      // The slave: the command of one delay ago, stopped by the block under the held bolt's end.
      commands.push_back(mapping.tool_position(master.read().p_master_handle_m));
      gripper.push_back(master.read().gripper_closure);
      const Vector3d set_point = commands.front();
      const double closure = gripper.front();
      commands.pop_front();
      gripper.pop_front();
      Vector3d F_contact = Vector3d::Zero();
      tool = set_point;
      if (held) {
        const Vector3d end = set_point - end_below_tool * up;
        const Vector3d across = end - rim_centre_base;
        const double off_axis = Eigen::Vector2d(across.x(), across.y()).norm();
        const bool over_block = std::max(std::abs(across.x()), std::abs(across.y())) < block_half_m;
        const double surface = off_axis < hole_radius_m - shank_radius_m ? rim_centre_base.z() - hole_depth_m
                               : over_block                              ? rim_centre_base.z()
                                                                         : 0.0;
        if (end.z() < surface) {
          F_contact = 800.0 * (surface - end.z()) * up;  // the arm's impedance pressing on it
          tool.z() += surface - end.z();
        }
        bolt_end = tool - end_below_tool * up;
        if (closure < 0.5) {
          held = false;
          out.released = true;
          const Vector3d a = bolt_end - rim_centre_base;
          out.end_off_axis_m = Eigen::Vector2d(a.x(), a.y()).norm();
          out.end_below_rim_m = -a.z();
          // Let go over the hole, it drops in (upright: the pads held it so); elsewhere it stays.
          out.in_hole = out.end_off_axis_m < hole_radius_m - shank_radius_m;
        }
      } else if (closure > 0.9 && !out.released) {
        // The pads close on the head when the tool is around it.
        const Vector3d head_top = bolt_base + bolt_height_m * up;
        const Vector3d e = tool - head_top;
        if (Eigen::Vector2d(e.x(), e.y()).norm() < 0.009 && e.z() < 0 && e.z() > -0.008) {
          held = true;
          end_below_tool = tool.z() - bolt_base.z();
        }
      }
      // What the operator feels: the contact, scaled down and saturated, and a damper on the
      // handle while it lasts (the stand-in for the passivity layer, which keeps the delayed
      // loop from ringing).
      Vector3d F_felt = feedback_scale * F_contact;
      if (F_felt.norm() > feedback_max_N) F_felt *= feedback_max_N / F_felt.norm();
      feedback.push_back(mapping.to_master(F_felt));
      Vector3d F_master = feedback.front();
      if (!feedback.front().isZero()) F_master -= feedback_damping_Ns_m * master.read().v_master_handle_m_s;
      master.command_force(F_master);
      feedback.pop_front();

      if (k % 33 == 0) {  // a left image: the parts the camera sees from where the tool is
        const Vector3d camera = tool - R_base_camera * p_camera_tool;
        ImageContent image;
        image.capture_s = t;
        image.display_s = t + delay_s;
        if (!held) {
          image.items.push_back(
              {1, R_base_camera.transpose() * (bolt_base + bolt_height_m * up - camera), bolt_height_m});
        }
        const Vector3d to_hole = rim_centre_base - tool;
        if (!hole_hidden_under_tool || Eigen::Vector2d(to_hole.x(), to_hole.y()).norm() > 0.04) {
          const Vector3d sight = rim_centre_base - camera;
          const Vector3d seen = rim_centre_base + seen_hole_offset_m + seen_hole_farther_m * sight.normalized();
          image.items.push_back({9, R_base_camera.transpose() * (seen - camera), 0.0});
        }
        for (int i = -2; table_marks && i <= 2; ++i)
          for (int j = -2; j <= 2; ++j) {
            // A grid fixed on the table (z = 0), the cells nearest the camera's axis.
            const Vector3d mark(0.04 * (std::floor(camera.x() / 0.04) + i) + 0.013,
                                0.04 * (std::floor(camera.y() / 0.04) + j) + 0.027, 0.0);
            const int id = 1000 + 100 * static_cast<int>(std::lround(mark.x() / 0.04)) +
                           static_cast<int>(std::lround(mark.y() / 0.04));
            image.items.push_back({id, R_base_camera.transpose() * (mark - camera), 0.0, true});
          }
        op.show(image);
      }
      OperatorView view;
      view.t_s = t;
      view.grasped_bolt = held ? 1 : -1;
      op.act(view, master);
      master.step(0.001);
    }
    out.place_attempts = op.place_attempts();
    out.judged = op.lowerings_judged();
    out.gave_up = op.gave_up();
    return out;
  }
};

TEST(HumanOperatorTask, PlacesTheBoltInTheHoleItSeesWithoutDelay) {
  ToyTask task;
  const ToyTask::Outcome out = task.run();
  ASSERT_TRUE(out.released);
  EXPECT_TRUE(out.in_hole) << "off the axis " << out.end_off_axis_m << " m, below the rim " << out.end_below_rim_m;
  EXPECT_EQ(out.place_attempts, 1);
  EXPECT_EQ(out.judged.by_feel + out.judged.by_look + out.judged.nothing_in_view, 1)
      << "each lowering judged once: felt " << out.judged.by_feel << ", seen " << out.judged.by_look;
  EXPECT_EQ(out.judged.nothing_in_view, 0) << "the hole is in the toy's view";
}

// Under 100 ms each way the stop on the hole's floor is felt a round trip after it happened; the
// hand moves and waits, and still places the bolt.
TEST(HumanOperatorTask, PlacesTheBoltUnderDelay) {
  ToyTask task;
  task.delay_s = 0.1;
  const ToyTask::Outcome out = task.run();
  ASSERT_TRUE(out.released);
  EXPECT_TRUE(out.in_hole) << "off the axis " << out.end_off_axis_m << " m, below the rim " << out.end_below_rim_m;
}

// A search that ends either with the bolt in the hole or with the model giving up.
void expect_never_let_go_on_the_rim(const ToyTask::Outcome& out) {
  if (out.released) {
    EXPECT_TRUE(out.in_hole) << "let go at " << out.end_off_axis_m << " m off the axis, " << out.end_below_rim_m
                             << " m below the rim";
  } else {
    EXPECT_TRUE(out.gave_up);
  }
}

// Its eyes put the hole 9 mm off: the first lowering lands on the rim, felt a round trip late. It
// must not let go on the rim: it searches, and places or gives up.
TEST(HumanOperatorTask, AStopOnTheRimUnderDelayIsNotTakenForTheFloor) {
  ToyTask task;
  task.delay_s = 0.1;
  task.seen_hole_offset_m = Vector3d(0.0, 0.009, 0.0);
  const ToyTask::Outcome out = task.run(60);
  EXPECT_GE(out.place_attempts, 2) << "the first stop is on the rim";
  expect_never_let_go_on_the_rim(out);
}

// 100 ms each way and nothing fed back (a master tank at H_min shows no force).
ToyTask nothing_fed_back_at_100_ms() {
  ToyTask task;
  task.delay_s = 0.1;
  task.feedback_scale = 0;
  return task;
}

// With nothing fed back, the look after each lowering must tell the floor from the rim: with the
// hole where the eyes see it, placed at the first lowering, judged by that look; with the eyes
// 9 mm off, the first lowering lands on the rim and is seen to, and the search never lets go there.
void expect_the_look_tells_the_floor_from_the_rim(const ToyTask& in_line) {
  const ToyTask::Outcome placed = in_line.run();
  ASSERT_TRUE(placed.released);
  EXPECT_TRUE(placed.in_hole) << "off the axis " << placed.end_off_axis_m << " m";
  EXPECT_EQ(placed.place_attempts, 1) << "seen to go in at the first lowering";
  EXPECT_EQ(placed.judged.by_look, 1);
  EXPECT_EQ(placed.judged.by_feel + placed.judged.nothing_in_view, 0);

  ToyTask off = in_line;
  off.seen_hole_offset_m = Vector3d(0.0, 0.009, 0.0);
  const ToyTask::Outcome out = off.run(60);
  EXPECT_GE(out.place_attempts, 2) << "the first lowering lands on the rim, and is seen to";
  EXPECT_EQ(out.judged.nothing_in_view, 0);
  expect_never_let_go_on_the_rim(out);
}

// Nothing is fed back: the hand goes down to its aim without feeling a stop either way. A look after the move tells the
// bolt on the floor from the bolt on the rim: the hole came as much closer as the hand went down, or it did not.
TEST(HumanOperatorTask, WithoutFeedbackTheLookAfterTheLoweringTellsTheFloorFromTheRim) {
  expect_the_look_tells_the_floor_from_the_rim(nothing_fed_back_at_100_ms());
}

// The hole out of view under the tool, as the eye-in-hand camera has it, and nothing fed back:
// the look after the lowering has only the table to judge by. Its grain moving in the image
// tells a bolt that went down from one that stopped on the rim.
TEST(HumanOperatorTask, WithTheHoleOutOfViewTheTableTellsTheFloorFromTheRim) {
  ToyTask in_line = nothing_fed_back_at_100_ms();
  in_line.hole_hidden_under_tool = true;
  const ToyTask::Outcome blind = in_line.run();
  ASSERT_GE(blind.place_attempts, 1);
  EXPECT_EQ(blind.judged.nothing_in_view, blind.place_attempts) << "without the table, nothing to judge by";

  in_line.table_marks = true;
  expect_the_look_tells_the_floor_from_the_rim(in_line);
}

// The eyes put the hole 9 mm aside and 14 mm high (a depth bias of over two SDs). The lowering
// aims 25 mm below that rim, 11 mm below the true one; the bolt stops on the rim, 14 mm below the
// rim the eyes believe in, deep enough to look in. Told the block's height, the operator puts the
// block's top that high over the table it sees, and the same stop is the rim.
TEST(HumanOperatorTask, TheBlocksHeightOverTheTableCorrectsTheEyesDepthError) {
  ToyTask fooled = nothing_fed_back_at_100_ms();
  fooled.hole_hidden_under_tool = true;
  fooled.table_marks = true;
  fooled.seen_hole_offset_m = Vector3d(0.0, 0.009, 0.014);
  const ToyTask::Outcome on_rim = fooled.run(60);
  ASSERT_TRUE(on_rim.released);
  EXPECT_FALSE(on_rim.in_hole) << "with the eyes' depth alone it lets go on the rim";
  EXPECT_EQ(on_rim.place_attempts, 1);

  ToyTask told = fooled;
  told.told_block_height_m = told.rim_centre_base.z();
  const ToyTask::Outcome out = told.run(60);
  EXPECT_GE(out.place_attempts, 2) << "the first lowering is seen to stop on the rim";
  expect_never_let_go_on_the_rim(out);
}

// The camera tilted 25 degrees and the eyes' depth 14 mm too far along the line of sight, as a
// monitor's depth errs: seen slantwise, that error puts the hole 6 mm aside as well as 13 mm low,
// more than the 3.5 mm the bolt has to spare. Told the block's height, the operator slides the hole
// back along the line of sight to that height over the table, which mends both: it places at the
// first lowering. (Lifting it straight up to that height would leave it 6 mm aside, on the rim.)
TEST(HumanOperatorTask, TheTableMendsADepthErrorAlongTheLineOfSightNotOnlyItsHeight) {
  ToyTask task = nothing_fed_back_at_100_ms();
  task.hole_hidden_under_tool = true;
  task.table_marks = true;
  task.camera_tilt_rad = 25 * M_PI / 180;
  task.seen_hole_farther_m = 0.014;
  task.told_block_height_m = task.rim_centre_base.z();
  const ToyTask::Outcome out = task.run(60);
  ASSERT_TRUE(out.released);
  EXPECT_TRUE(out.in_hole) << "off the axis " << out.end_off_axis_m << " m, below the rim " << out.end_below_rim_m;
  EXPECT_EQ(out.place_attempts, 1);
}

}  // namespace
}  // namespace vfix::sim
