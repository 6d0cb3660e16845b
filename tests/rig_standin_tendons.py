"""A stand-in for a real rig with tendons: tests/rig_standin.py's driver (encoders and
loadcells only, /tsm/command taken, real time at 100 Hz, the README's handshake) in front of a plant whose values
only the caller knows: tsm_plant's model class (tendons, sheath, motor, amplifier) with the
values of a JSON file, as a rig's physics that an identification must find. Each period it
publishes sample k, takes the newest command in during the period and integrates the
period with it (so the command answering sample k acts over [t_k, t_k+1): no latency in the
plant's terms). It waits for that command when it is late (``drive(patient=True)``), so its
runs do not depend on the machine's load. Used by tests/test_identify.py.

    python tests/rig_standin_tendons.py NAMESPACE SAMPLES VALUES.json SEED [evaluation]

``evaluation``: the joint encoder a bench's tracker (on tsm/joint_tracker), as the README
says a driver publishes it when the scenario's joint encoder is for evaluation only.
"""

from __future__ import annotations

import dataclasses
import json
import sys

from rig_standin import drive


def main() -> int:
    from tsm_plant.plant import TsmPlant
    from tsm_tools import scenarios
    namespace, samples, values, seed = sys.argv[1], int(sys.argv[2]), json.loads(open(sys.argv[3]).read()), sys.argv[4]
    params = scenarios.load('rig-experiment', values={'tsm_plant': {**values, 'command_latency': 0.0}}).plant
    plant = TsmPlant(dataclasses.replace(params, seed=int(seed)), engine='compiled')

    def measure() -> tuple[tuple[float, float], tuple[float, float]]:
        m = plant.measure()
        return (m.actuator, m.joint), (m.tension_1, m.tension_2)

    use = sys.argv[5] if len(sys.argv) > 5 else 'control'
    return drive(namespace, samples, measure, plant.step, use, patient=True)


if __name__ == '__main__':
    sys.exit(main())
