format_version: 1
feature_channels: 1
signatures:
  - name: bright-playa
    description: smooth bright ground
    science_value: 0.6
    model:
      kind: gaussian
      features:
        - {name: grey_mean, center: 0.7, scale: 0.1}
      ranges:
        - {name: nodata_fraction, max: 0.2}
  - name: black-frame
    science_value: 0
    artefact: true
    model: {kind: logistic, bias: -2, features: [{name: grey_std, center: 0.1, scale: 0.05, weight: -1.5}]}
