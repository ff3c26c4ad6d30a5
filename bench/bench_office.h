#pragma once
// The benches' office: the default office (seed 1) and the rig at the centre of its first office
// room, offset a little from the symmetry axes, head 0.30 m up (bench_sim, bench_time_to_error).
#include "bv/scenes/generator.h"
#include "bv/sim/rig.h"

namespace bv::bench {

struct Office {
  scenes::Scene scene;
  RigPose pose;
};

inline Office defaultOffice() {
  const scenes::OfficeParams params;
  const scenes::FloorPlan plan = scenes::generateFloorPlan(params, 1);
  Office o{scenes::buildScene(plan), RigPose{}};
  const scenes::Room* room = &plan.rooms[0];
  for (const scenes::Room& r : plan.rooms)
    if (r.kind == scenes::RoomKind::Office) {
      room = &r;
      break;
    }
  o.pose.headWorld = Vec3(0.5 * (room->rect.lo.x() + room->rect.hi.x()) + 0.13,
                          0.5 * (room->rect.lo.y() + room->rect.hi.y()) + 0.07, 0.30);
  return o;
}

}  // namespace bv::bench
