services: {enabled: true, reset: /r, save_map: /s, save_directory: /tmp/m}
log: {level: debug}
postprocess: {fusion: {enabled: false}}
