<?xml version="1.0" encoding="UTF-8"?>
<!-- single_left: one slow object in the right lane of a two-lane road; the learner starts behind it in the same lane, so the only way past is on the left. -->
<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">
    <!-- The demonstrator: SUMO's SL2015 sublane driver, which overtakes slower leaders
         on the left only (lcOvertakeRight="0"). -->
    <vType id="expert" vClass="passenger" length="4.5" width="1.8" maxSpeed="14.0" accel="2.6" decel="4.5"
           sigma="0.0" laneChangeModel="SL2015" latAlignment="center" maxSpeedLat="1.5"
           lcSpeedGain="10.0" lcOvertakeRight="0" lcKeepRight="1.0">
        <param key="aif.role" value="expert"/>
    </vType>
    <!-- The learner's car: driven by an agent through a road-frame velocity; the high lateral
         acceleration lets a commanded lateral speed take effect within one step. -->
    <vType id="learner" vClass="passenger" length="4.5" width="1.8" maxSpeed="16.0" accel="3.0" decel="6.0"
           sigma="0.0" laneChangeModel="SL2015" latAlignment="center" maxSpeedLat="3.0" lcAccelLat="50">
        <param key="aif.role" value="learner"/>
    </vType>
    <!-- The slower dynamic objects: keep their lane, at the speed drawn per episode. -->
    <vType id="object" vClass="passenger" length="4.5" width="1.8" maxSpeed="10.0" sigma="0.0"
           laneChangeModel="SL2015" latAlignment="center" maxSpeedLat="0.3"
           lcStrategic="-1" lcSpeedGain="0" lcKeepRight="0" lcCooperative="-1" lcSublane="0">
        <param key="aif.role" value="object"/>
    </vType>
    <route id="ahead" edges="road"/>
    <!-- The learner's car; its departure attributes are defaults for viewing the scenario,
         each episode draws them from the aif.start ranges. -->
    <vehicle id="ego" type="learner" route="ahead" depart="0" departLane="0" departPos="20" departSpeed="12">
        <param key="aif.start.pos_m" value="10 30"/>
        <param key="aif.start.speed_mps" value="10 13"/>
        <param key="aif.success_margin_m" value="10"/>
        <param key="aif.time_limit_s" value="40"/>
    </vehicle>
    <!-- gap_m: distance ahead of the learner, front bumper to front bumper [m] -->
    <vehicle id="obj0" type="object" route="ahead" depart="0" departLane="0" departPos="50" departSpeed="7">
        <param key="aif.start.gap_m" value="20 40"/>
        <param key="aif.start.speed_mps" value="5 8"/>
    </vehicle>
</routes>
