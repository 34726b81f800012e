# yamllint configuration of tests/e2e/manifests_test.sh: the default rules,
# with longer lines and no required "---" at the start of a file.
extends: default
rules:
  line-length:
    max: 120
  document-start: disable
