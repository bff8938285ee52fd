// A world built in code rather than read from a scene file (tumble/sim/world_builder.hpp): a box
// dropped onto the ground beside a sphere rolling off, stepped for a second; prints the box's
// resting height (its half size, 0.1 m, plus the barrier's gap of a few micrometres).
#include <cstdio>
#include <exception>

#include "tumble/sim/simulation.hpp"
#include "tumble/sim/world_builder.hpp"

int main() {
  try {
    tumble::WorldBuilder builder;
    builder.world().ground = tumble::GroundPlane{};  // z = 0, normal +z
    builder.world().settings.time_step = 1.0 / 60.0;
    tumble::BodySettings box;
    box.name = "box";
    box.shape = tumble::BoxShape{{0.2, 0.2, 0.2}};
    box.density = 500.0;
    box.position = {0.0, 0.0, 0.3};
    builder.add_body(box);
    tumble::BodySettings ball;
    ball.name = "ball";
    ball.shape = tumble::SphereShape{0.1};
    ball.position = {0.5, 0.0, 0.2};
    ball.velocity = {1.0, 0.0, 0.0};
    builder.add_body(ball);
    tumble::Simulation simulation(builder.build());
    for (int step = 0; step < 60; ++step)
      if (!simulation.step().newton.converged) {
        std::fprintf(stderr, "step %d did not converge\n", step + 1);
        return 3;
      }
    std::printf("box z = %.6f m\n", simulation.body_states()[0].position.z());
  } catch (const tumble::BuildError& e) {
    std::fprintf(stderr, "%s: %s\n", e.field().c_str(), e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
