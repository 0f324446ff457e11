# A small apartment for the embodied benchmark (evaluation/embodied/tasks.jsonl).
# Schema: runtime/agent/home.py. Coordinates in metres; the robot starts in the living room.
name: demo-apartment
start: living room
landmarks:
  - {name: kitchen, x: 4.0, y: 1.5, aliases: [galley]}
  - {name: pantry, x: 5.2, y: 0.4, aliases: [larder]}
  - {name: living room, x: 0.0, y: 0.0, aliases: [lounge]}
  - {name: reception, x: -3.0, y: 2.0, aliases: [front desk]}
  - {name: dining room, x: 2.0, y: 3.0}
objects:
  kitchen:
    - {label: orange, count: 3}
    - {label: greek yogurt}
    - {label: bread}
    - {label: eggs, count: 6}
    - {label: chicken breast, count: 2}
    - {label: spinach}
    - {label: tomatoes, count: 4}
    - {label: rice}
    - {label: milk}
    - {label: apples, count: 2}
    - {label: cheddar cheese}
    - {label: chair}
    - {label: kettle}
  pantry:
    - {label: rolled oats}
    - {label: peanut butter}
    - {label: canned black beans, count: 2}
    - {label: pasta}
    - {label: lentils}
    - {label: canned tuna, count: 3}
  dining room:
    - {label: chair, count: 4}
    - {label: table}
people:
  reception: {name: guest, says: "I'm allergic to peanuts and I'd like something light."}
faults: {navigation_failure: 0.0, detection_miss: 0.0, false_detection: 0.0, confidence_noise: 0.0, seed: 0}
