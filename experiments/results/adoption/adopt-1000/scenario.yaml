extends: normal
name: adopt-1000
learning:
  adopt_episodes: 1000
