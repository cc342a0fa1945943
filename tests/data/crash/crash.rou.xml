<?xml version="1.0" encoding="UTF-8"?>
<!-- A purpose-built scenario for collision detection: the learner is driven into an object. -->
<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">
    <vType id="expert" vClass="passenger" length="4.5" width="1.8" laneChangeModel="SL2015">
        <param key="aif.role" value="expert"/>
    </vType>
    <vType id="learner" vClass="passenger" length="4.5" width="1.8" maxSpeed="20.0" sigma="0.0"
           laneChangeModel="SL2015" maxSpeedLat="3.0" lcAccelLat="50">
        <param key="aif.role" value="learner"/>
    </vType>
    <vType id="object" vClass="passenger" length="4.5" width="1.8" maxSpeed="10.0" sigma="0.0"
           laneChangeModel="SL2015" lcStrategic="-1" lcSpeedGain="0" lcKeepRight="0" lcSublane="0">
        <param key="aif.role" value="object"/>
    </vType>
    <route id="ahead" edges="road"/>
    <vehicle id="ego" type="learner" route="ahead" depart="0" departLane="0" departPos="20">
        <param key="aif.start.pos_m" value="20 20"/>
        <param key="aif.start.speed_mps" value="15 15"/>
        <param key="aif.success_margin_m" value="10"/>
        <param key="aif.time_limit_s" value="30"/>
    </vehicle>
    <vehicle id="obj0" type="object" route="ahead" depart="0" departLane="0" departPos="50">
        <param key="aif.start.gap_m" value="30 30"/>
        <param key="aif.start.speed_mps" value="5 5"/>
    </vehicle>
</routes>
