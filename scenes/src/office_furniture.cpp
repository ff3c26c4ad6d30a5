// The office generator's furniture catalogue (office_detail.h).
#include <algorithm>
#include <vector>

#include "office_detail.h"

namespace bv::scenes::detail {

Item box(const Frame& f, double a0, double w, double d0, double d, double h, Label label, std::uint16_t m) {
  Item it;
  it.label = label;
  it.parts.push_back(f.part(a0, a0 + w, d0, d0 + d, 0.0, h, label, m));
  return it;
}

Item chair(Rng& rng, const Frame& f, double a0, double d0, const RoomMaterials& m) {
  // Footprint 0.55 x 0.55 at along [a0, a0 + 0.55], depth [d0, d0 + 0.55]; the back rest is at
  // the far side (depth d0 + 0.55), i.e. the chair faces -n of the frame.
  Item it;
  it.label = Label::Chair;
  const double seat = rng.uniform(0.44, 0.50);
  it.parts.push_back(f.part(a0, a0 + 0.55, d0, d0 + 0.55, 0.0, 0.05, Label::Chair, m.metal));
  it.parts.push_back(f.part(a0 + 0.245, a0 + 0.305, d0 + 0.245, d0 + 0.305, 0.05, seat - 0.07, Label::Chair, m.metal));
  it.parts.push_back(f.part(a0 + 0.035, a0 + 0.515, d0 + 0.035, d0 + 0.515, seat - 0.07, seat, Label::Chair, m.fabric));
  it.parts.push_back(f.part(a0 + 0.055, a0 + 0.495, d0 + 0.455, d0 + 0.515, seat, seat + rng.uniform(0.40, 0.55),
                            Label::Chair, m.fabric));
  return it;
}

std::vector<Item> workstation(Rng& rng, const Frame& f, double a0, double d0, const RoomMaterials& m, double width) {
  const double drawn = rng.uniform(1.2, 1.8), d = rng.uniform(0.6, 0.8), h = rng.uniform(0.72, 0.76);
  const double w = width > 0 ? width : drawn;
  Item desk;
  desk.label = Label::Desk;
  desk.parts.push_back(f.part(a0, a0 + w, d0, d0 + d, h - 0.025, h, Label::Desk, m.desk));
  desk.parts.push_back(f.part(a0, a0 + 0.025, d0, d0 + d, 0.0, h - 0.025, Label::Desk, m.desk));
  desk.parts.push_back(f.part(a0 + w - 0.025, a0 + w, d0, d0 + d, 0.0, h - 0.025, Label::Desk, m.desk));
  Item monitor;
  monitor.label = Label::Monitor;
  const double mw = rng.uniform(0.5, 0.6), mh = rng.uniform(0.30, 0.38);
  const double ma = a0 + 0.5 * (w - mw);
  monitor.parts.push_back(f.part(ma, ma + mw, d0 + 0.12, d0 + 0.17, h, h + mh, Label::Monitor, m.monitor));
  return {desk, monitor, chair(rng, f, a0 + 0.5 * w - 0.275, d0 + d + 0.05, m)};
}

Item shelf(Rng& rng, const Frame& f, double a0, const RoomMaterials& m, double ceilingM) {
  return box(f, a0, rng.uniform(0.8, 1.0), kWallGap, rng.uniform(0.3, 0.4),
             std::min(rng.uniform(1.8, 2.0), ceilingM - 0.1), Label::Shelf, m.shelf);
}

Item cabinet(Rng& rng, const Frame& f, double a0, const RoomMaterials& m) {
  return box(f, a0, rng.uniform(0.8, 1.2), kWallGap, rng.uniform(0.45, 0.6), rng.uniform(0.75, 1.3), Label::Cabinet,
             m.cabinet);
}

Item couch(Rng& rng, const Frame& f, double a0, const RoomMaterials& m) {
  const double w = rng.uniform(1.6, 2.2), d = rng.uniform(0.8, 0.95);
  const double d0 = kWallGap;
  Item it;
  it.label = Label::Couch;
  it.parts.push_back(f.part(a0, a0 + w, d0, d0 + d, 0.0, 0.42, Label::Couch, m.fabric));
  it.parts.push_back(f.part(a0, a0 + w, d0, d0 + 0.2, 0.42, 0.8, Label::Couch, m.fabric));
  it.parts.push_back(f.part(a0, a0 + 0.15, d0 + 0.2, d0 + d, 0.42, 0.6, Label::Couch, m.fabric));
  it.parts.push_back(f.part(a0 + w - 0.15, a0 + w, d0 + 0.2, d0 + d, 0.42, 0.6, Label::Couch, m.fabric));
  return it;
}

Item plant(Rng& rng, const Frame& f, double a0, double d0, const RoomMaterials& m) {
  const double s = rng.uniform(0.5, 0.7), pot = 0.35;
  Item it;
  it.label = Label::Plant;
  it.parts.push_back(f.part(a0 + 0.5 * (s - pot), a0 + 0.5 * (s + pot), d0 + 0.5 * (s - pot), d0 + 0.5 * (s + pot), 0.0,
                            0.35, Label::Plant, m.cabinet));
  it.parts.push_back(f.part(a0, a0 + s, d0, d0 + s, 0.35, rng.uniform(1.1, 1.6), Label::Plant, m.plant));
  return it;
}

}  // namespace bv::scenes::detail
