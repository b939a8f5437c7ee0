# The paper's raw-point-cloud dataset (Sec. VIII-B, Table V): dish racks, the stemware holder,
# the closet rod with hangers, pen and cup holders; features from the simulated noisy Kinect
# clouds (objects fused from 5 views, areas from one view). The paper's tuning fork is left out:
# its prongs are too thin for the simulated Kinect to see (fewer than 30 points from 5 views).
name: raw_clouds
kind: stability
seed: 0
cloud_source: perceived
cloud_spacing_m: 0.005
pairs:
- objects: [plate_3, plate_4, bowl_2]
  areas: [dish_rack_spikes_2, dish_rack_slots_2, dish_rack_wire_2]
- objects: [martini_glass_3, martini_glass_4]
  areas: [stemware_holder_rails_2]
- objects: [hanger_1, hanger_2]
  areas: [hanging_rod_closet_1]
- objects: [pen_1, pen_2, spoon_2, pen_3]
  areas: [pen_holder_cup_2]
placements_per_pair: 1800
shard_size: 100
location_spacing_m: 0.02
