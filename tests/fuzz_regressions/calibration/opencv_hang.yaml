%YAML:1.0
---%YAML:%YAML:1.01
ima
-colsmage_wi