name: close-in
rules:
- if:
    time: [1, 19]
    heading: [0, 225]
  then: {turn: -20, speed: 0}
  strength: 0.4523117822548799
  sd: 0.24188225541763625
- if:
    time: [0, 18]
    last_turn: [-20, -20]
    bearing: [315, 135]
    heading: [0, 180]
    speed: [50, 900]
    range: [750, 2750]
  then: {turn: 90, speed: 450}
  strength: 0.45148764957460874
  sd: 0.2561563969525688
- if:
    time: [1, 18]
    heading: [315, 225]
    speed: [200, 300]
    range: [0, 1000]
  then: {turn: -20, speed: 0}
  strength: 0.7926143247027543
  sd: 0.26334873649046947
- if:
    time: [2, 18]
    bearing: [315, 180]
    heading: [0, 225]
    range: [250, 750]
  then: {turn: -20, speed: 0}
  strength: 0.6233033298056717
  sd: 0.28623526724814174
- if:
    time: [0, 16]
    last_turn: [-20, -20]
    bearing: [225, 315]
    heading: [180, 45]
    speed: [150, 900]
  then: {turn: -90, speed: 600}
  strength: 0.37719705124617176
  sd: 0.26684187939934434
- if:
    time: [2, 19]
    bearing: [0, 90]
    heading: [0, 90]
    speed: [100, 300]
    range: [750, 1000]
  then: {turn: 90, speed: 150}
  strength: 0.8266491844345192
  sd: 0.25260638527158175
- if:
    time: [1, 18]
    last_turn: [-90, 45]
    bearing: [0, 135]
    heading: [0, 90]
    speed: [150, 400]
    range: [0, 1000]
  then: {turn: 90, speed: 150}
  strength: 0.8456243714708434
  sd: 0.2318698666930722
- if:
    time: [1, 16]
    bearing: [315, 0]
    heading: [315, 0]
    speed: [350, 750]
    range: [1000, 2750]
  then: {turn: -20, speed: 450}
  strength: 0.6954446869614396
  sd: 0.27790665890141775
- if:
    time: [1, 16]
    bearing: [315, 0]
    heading: [270, 315]
    speed: [100, 800]
    range: [2250, 2250]
  then: {turn: 45, speed: 300}
  strength: 0.4421129673127865
  sd: 0.3217314776468703
- if:
    time: [1, 18]
    last_turn: [-90, -20]
    heading: [0, 270]
    speed: [150, 400]
    range: [0, 750]
  then: {turn: 90, speed: 0}
  strength: 0.6855741264842511
  sd: 0.3072805306452025
- if:
    time: [0, 17]
    bearing: [0, 135]
    heading: [315, 180]
    speed: [0, 800]
    range: [1500, 2750]
  then: {turn: -20, speed: 450}
  strength: 0.5202344620054177
  sd: 0.2742971911758459
- if:
    last_turn: [-45, 90]
    bearing: [0, 135]
    heading: [0, 135]
    range: [1000, 1750]
  then: {turn: 90, speed: 450}
  strength: 0.5746409528688984
  sd: 0.2879498731084119
- if:
    time: [1, 18]
    last_turn: [-90, 45]
    bearing: [90, 0]
    heading: [0, 225]
    speed: [150, 300]
    range: [0, 1000]
  then: {turn: -20, speed: 0}
  strength: 0.6144212830199626
  sd: 0.3059591183054349
- if:
    time: [2, 19]
    last_turn: [90, 90]
    bearing: [270, 315]
    heading: [0, 0]
    speed: [150, 200]
    range: [0, 500]
  then: {turn: -20, speed: 450}
  strength: 0.5939137560992946
  sd: 0.3245621771703624
- if:
    time: [0, 13]
    last_turn: [-45, 45]
    bearing: [225, 0]
    heading: [45, 45]
    speed: [0, 900]
    range: [0, 2750]
  then: {turn: -90, speed: 300}
  strength: 0.5476611472192384
  sd: 0.3044150389702887
- if:
    time: [0, 18]
    last_turn: [-90, 45]
    bearing: [270, 45]
    heading: [135, 270]
    speed: [250, 1000]
  then: {turn: -90, speed: 600}
  strength: 0.7275577607619403
  sd: 0.278094951462696
- if:
    time: [1, 17]
    bearing: [225, 315]
    heading: [225, 90]
    speed: [150, 950]
  then: {turn: -90, speed: 600}
  strength: 0.7184153864390598
  sd: 0.28642403914779707
- if:
    time: [7, 8]
    bearing: [90, 0]
    heading: [0, 270]
    speed: [100, 300]
    range: [250, 750]
  then: {turn: -20, speed: 0}
  strength: 0.7495598675133511
  sd: 0.28777691411898726
- if:
    time: [0, 18]
    last_turn: [-90, 45]
    bearing: [0, 180]
    heading: [0, 180]
    speed: [50, 900]
    range: [250, 2750]
  then: {turn: 90, speed: 450}
  strength: 0.7352847409550038
  sd: 0.3147132853205708
- if:
    time: [2, 17]
    last_turn: [-45, 90]
    bearing: [180, 0]
    heading: [225, 0]
    speed: [0, 950]
    range: [1000, 1250]
  then: {turn: -90, speed: 300}
  strength: 0.8316278032161213
  sd: 0.22940080859311643
- if:
    time: [1, 15]
    bearing: [270, 0]
    speed: [0, 800]
    range: [1250, 2750]
  then: {turn: -20, speed: 450}
  strength: 0.7454547148597858
  sd: 0.289002007291956
- if:
    time: [0, 16]
    last_turn: [-90, -20]
    bearing: [270, 135]
    heading: [315, 315]
    speed: [350, 850]
    range: [0, 2750]
  then: {turn: -20, speed: 450}
  strength: 0.38089147902596754
  sd: 0.21203662429968065
- if:
    bearing: [0, 135]
    heading: [0, 135]
    range: [500, 750]
  then: {turn: 90, speed: 450}
  strength: 0.5684280011960043
  sd: 0.29595609879161366
- if:
    time: [2, 19]
    bearing: [0, 180]
    heading: [0, 180]
    speed: [0, 950]
    range: [750, 2750]
  then: {turn: 90, speed: 450}
  strength: 0.7749407827018253
  sd: 0.28088593534875583
- if:
    time: [1, 18]
    bearing: [90, 0]
    heading: [0, 225]
    speed: [150, 250]
    range: [0, 1000]
  then: {turn: -20, speed: 0}
  strength: 0.7581384827914931
  sd: 0.3108130152355162
