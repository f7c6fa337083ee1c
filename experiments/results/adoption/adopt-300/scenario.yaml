extends: normal
name: adopt-300
learning:
  adopt_episodes: 300
