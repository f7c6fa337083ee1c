extends: normal
name: control
