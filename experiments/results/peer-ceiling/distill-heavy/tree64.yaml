name: ppo-tree-64
rules:
- if:
    last_turn: [-90, -45]
    range: [0, 500]
  then: {turn: -90, speed: 0}
  strength: 0.5
  sd: 0.0
- if:
    last_turn: [-90, -45]
    bearing: [0, 135]
    heading: [0, 135]
    range: [750, 750]
  then: {turn: 0, speed: 150}
  strength: 0.5
  sd: 0.0
- if:
    last_turn: [-90, -45]
    bearing: [0, 135]
    heading: [180, 315]
    range: [750, 750]
  then: {turn: -90, speed: 0}
  strength: 0.5
  sd: 0.0
- if:
    last_turn: [-90, -45]
    bearing: [180, 315]
    heading: [0, 135]
    range: [750, 750]
  then: {turn: -90, speed: 0}
  strength: 0.5
  sd: 0.0
- if:
    last_turn: [-90, -45]
    bearing: [180, 270]
    heading: [180, 315]
    range: [750, 750]
  then: {turn: -90, speed: 450}
  strength: 0.5
  sd: 0.0
- if:
    last_turn: [-90, -45]
    bearing: [315, 315]
    heading: [180, 315]
    range: [750, 750]
  then: {turn: -45, speed: 150}
  strength: 0.5
  sd: 0.0
- if:
    last_turn: [-20, 90]
    bearing: [0, 0]
    heading: [0, 0]
    range: [0, 750]
  then: {turn: 20, speed: 0}
  strength: 0.5
  sd: 0.0
- if:
    last_turn: [-20, 90]
    bearing: [0, 0]
    heading: [45, 180]
    range: [0, 750]
  then: {turn: 90, speed: 0}
  strength: 0.5
  sd: 0.0
- if:
    last_turn: [-20, 90]
    bearing: [45, 135]
    heading: [0, 45]
    range: [0, 750]
  then: {turn: 20, speed: 0}
  strength: 0.5
  sd: 0.0
- if:
    last_turn: [-20, 90]
    bearing: [45, 135]
    heading: [90, 180]
    range: [0, 750]
  then: {turn: 90, speed: 450}
  strength: 0.5
  sd: 0.0
- if:
    last_turn: [-20, 90]
    bearing: [180, 315]
    heading: [0, 0]
    range: [0, 750]
  then: {turn: -90, speed: 0}
  strength: 0.5
  sd: 0.0
- if:
    last_turn: [-20, 90]
    bearing: [180, 315]
    heading: [45, 135]
    range: [0, 750]
  then: {turn: 90, speed: 0}
  strength: 0.5
  sd: 0.0
- if:
    last_turn: [-20, 90]
    bearing: [180, 315]
    heading: [180, 180]
    range: [0, 750]
  then: {turn: -90, speed: 600}
  strength: 0.5
  sd: 0.0
- if:
    last_turn: [-20, 90]
    heading: [225, 270]
    range: [0, 750]
  then: {turn: -90, speed: 0}
  strength: 0.5
  sd: 0.0
- if:
    last_turn: [-20, 90]
    bearing: [0, 135]
    heading: [315, 315]
    range: [0, 750]
  then: {turn: 20, speed: 0}
  strength: 0.5
  sd: 0.0
- if:
    last_turn: [-20, 90]
    bearing: [180, 315]
    heading: [315, 315]
    range: [0, 750]
  then: {turn: -90, speed: 0}
  strength: 0.5
  sd: 0.0
- if:
    time: [0, 15]
    bearing: [0, 0]
    heading: [0, 0]
    range: [1000, 1000]
  then: {turn: -20, speed: 150}
  strength: 0.5
  sd: 0.0
- if:
    time: [16, 19]
    bearing: [0, 0]
    heading: [0, 0]
    range: [1000, 1000]
  then: {turn: 0, speed: 300}
  strength: 0.5
  sd: 0.0
- if:
    time: [0, 18]
    bearing: [0, 0]
    heading: [45, 45]
    range: [1000, 1000]
  then: {turn: 90, speed: 150}
  strength: 0.5
  sd: 0.0
- if:
    time: [19, 19]
    bearing: [0, 0]
    heading: [45, 45]
    range: [1000, 1000]
  then: {turn: 20, speed: 300}
  strength: 0.5
  sd: 0.0
- if:
    time: [0, 9]
    bearing: [0, 0]
    heading: [90, 180]
    range: [1000, 1000]
  then: {turn: 90, speed: 0}
  strength: 0.5
  sd: 0.0
- if:
    time: [10, 19]
    bearing: [0, 0]
    heading: [90, 180]
    range: [1000, 1000]
  then: {turn: 90, speed: 150}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [0, 0]
    heading: [225, 270]
    range: [1000, 1000]
  then: {turn: -90, speed: 150}
  strength: 0.5
  sd: 0.0
- if:
    time: [0, 17]
    bearing: [0, 0]
    heading: [315, 315]
    range: [1000, 1000]
  then: {turn: -20, speed: 150}
  strength: 0.5
  sd: 0.0
- if:
    time: [18, 19]
    bearing: [0, 0]
    heading: [315, 315]
    range: [1000, 1000]
  then: {turn: 20, speed: 300}
  strength: 0.5
  sd: 0.0
- if:
    time: [0, 15]
    last_turn: [-90, -45]
    bearing: [0, 0]
    heading: [0, 0]
    range: [1250, 1250]
  then: {turn: -20, speed: 300}
  strength: 0.5
  sd: 0.0
- if:
    time: [0, 14]
    last_turn: [-20, -20]
    bearing: [0, 0]
    heading: [0, 0]
    range: [1250, 1250]
  then: {turn: 0, speed: 300}
  strength: 0.5
  sd: 0.0
- if:
    time: [15, 15]
    last_turn: [-20, -20]
    bearing: [0, 0]
    heading: [0, 0]
    range: [1250, 1250]
  then: {turn: -20, speed: 300}
  strength: 0.5
  sd: 0.0
- if:
    time: [0, 15]
    last_turn: [0, 90]
    bearing: [0, 0]
    heading: [0, 0]
    range: [1250, 1250]
  then: {turn: -20, speed: 300}
  strength: 0.5
  sd: 0.0
- if:
    time: [16, 19]
    bearing: [0, 0]
    heading: [0, 0]
    range: [1250, 1250]
  then: {turn: 0, speed: 300}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [0, 0]
    heading: [45, 180]
    range: [1250, 1250]
  then: {turn: 20, speed: 300}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [0, 0]
    heading: [225, 270]
    range: [1250, 1250]
  then: {turn: -90, speed: 150}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [0, 0]
    heading: [315, 315]
    speed: [0, 200]
    range: [1250, 1250]
  then: {turn: -20, speed: 300}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [0, 0]
    heading: [315, 315]
    speed: [250, 1000]
    range: [1250, 1250]
  then: {turn: -20, speed: 300}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [45, 45]
    heading: [0, 0]
    range: [1000, 1000]
  then: {turn: 90, speed: 150}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [45, 45]
    heading: [0, 0]
    range: [1250, 1250]
  then: {turn: 90, speed: 300}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [45, 45]
    heading: [45, 90]
    range: [1000, 1250]
  then: {turn: 90, speed: 300}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [45, 45]
    heading: [135, 315]
    range: [1000, 1250]
  then: {turn: 90, speed: 150}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [90, 135]
    heading: [0, 0]
    range: [1000, 1250]
  then: {turn: 90, speed: 0}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [90, 135]
    heading: [45, 180]
    range: [1000, 1250]
  then: {turn: 90, speed: 450}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [90, 135]
    heading: [225, 315]
    range: [1000, 1250]
  then: {turn: 90, speed: 0}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [0, 0]
    heading: [0, 45]
    speed: [0, 800]
    range: [1500, 3000]
  then: {turn: 0, speed: 600}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [0, 0]
    heading: [90, 270]
    speed: [0, 800]
    range: [1500, 1750]
  then: {turn: 20, speed: 450}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [0, 0]
    heading: [315, 315]
    speed: [0, 800]
    range: [1500, 1750]
  then: {turn: -20, speed: 600}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [0, 0]
    heading: [90, 315]
    speed: [0, 800]
    range: [2000, 3000]
  then: {turn: 0, speed: 600}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [0, 0]
    speed: [850, 850]
    range: [1500, 3000]
  then: {turn: -20, speed: 600}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [0, 0]
    speed: [900, 1000]
    range: [1500, 3000]
  then: {turn: 20, speed: 600}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [45, 45]
    heading: [0, 0]
    range: [1500, 3000]
  then: {turn: 20, speed: 450}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [45, 45]
    heading: [45, 315]
    range: [1500, 2000]
  then: {turn: 90, speed: 450}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [45, 45]
    heading: [45, 315]
    range: [2250, 3000]
  then: {turn: 45, speed: 600}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [90, 135]
    range: [1500, 3000]
  then: {turn: 90, speed: 450}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [180, 315]
    heading: [0, 0]
    range: [1000, 1250]
  then: {turn: -90, speed: 150}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [180, 315]
    heading: [0, 0]
    range: [1500, 3000]
  then: {turn: -20, speed: 600}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [180, 180]
    heading: [45, 135]
    range: [1000, 3000]
  then: {turn: 90, speed: 450}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [225, 315]
    heading: [45, 135]
    range: [1000, 1250]
  then: {turn: 90, speed: 0}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [225, 315]
    heading: [45, 135]
    range: [1500, 3000]
  then: {turn: -90, speed: 600}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [180, 225]
    heading: [180, 180]
    range: [1000, 1250]
  then: {turn: -90, speed: 600}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [180, 225]
    heading: [225, 315]
    range: [1000, 1250]
  then: {turn: -90, speed: 450}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [180, 225]
    heading: [180, 315]
    range: [1500, 3000]
  then: {turn: -90, speed: 600}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [270, 270]
    heading: [180, 315]
    range: [1000, 1000]
  then: {turn: -90, speed: 450}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [315, 315]
    heading: [180, 270]
    range: [1000, 1000]
  then: {turn: -45, speed: 150}
  strength: 0.5
  sd: 0.0
- if:
    bearing: [315, 315]
    heading: [315, 315]
    range: [1000, 1000]
  then: {turn: -90, speed: 150}
  strength: 0.5
  sd: 0.0
- if:
    last_turn: [-90, 0]
    bearing: [270, 315]
    heading: [180, 315]
    range: [1250, 3000]
  then: {turn: -90, speed: 450}
  strength: 0.5
  sd: 0.0
- if:
    last_turn: [20, 90]
    bearing: [270, 315]
    heading: [180, 315]
    range: [1250, 3000]
  then: {turn: -45, speed: 450}
  strength: 0.5
  sd: 0.0
